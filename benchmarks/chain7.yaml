# 7R spatial chain (modified DH, alternating alpha = -+pi/2, small link offsets a4, a5
# and joint offsets on q2, q6).  The elbow joint q4 is coupled to the shoulder q2.
name: chain7
gravity: [0, 0, -9.81]
kinematics:
  dh:
    convention: modified
    joints:
      - {name: q1, type: revolute, a: 0.0, alpha: 0.0, d: 0.34, offset: 0.0}
      - {name: q2, type: revolute, a: 0.0, alpha: -1.5707963267948966, d: 0.0, offset: 0.1}
      - {name: q3, type: revolute, a: 0.0, alpha: 1.5707963267948966, d: 0.4, offset: 0.0}
      - {name: q4, type: revolute, a: 0.05, alpha: -1.5707963267948966, d: 0.0, offset: 0.0}
      - {name: q5, type: revolute, a: -0.05, alpha: 1.5707963267948966, d: 0.39, offset: 0.0}
      - {name: q6, type: revolute, a: 0.0, alpha: -1.5707963267948966, d: 0.0, offset: 0.2}
      - {name: q7, type: revolute, a: 0.0, alpha: 1.5707963267948966, d: 0.126, offset: 0.0}
links:
  # cylinders from each joint frame towards the next joint, COM mid-way
  - {mass: 4.0, com: [0.0, 0.0, -0.1], inertia: {xx: 0.007033, yy: 0.007033, zz: 0.0098, xy: 0.0, xz: 0.0, yz: 0.0}}
  - {mass: 4.0, com: [0.0, -0.2, 0.0], inertia: {xx: 0.058233, yy: 0.0098, zz: 0.058233, xy: 0.0, xz: 0.0, yz: 0.0}}
  - {mass: 3.0, com: [0.025, 0.0, 0.0], inertia: {xx: 0.0043, yy: 0.0043, zz: 0.0054, xy: 0.0, xz: 0.0, yz: 0.0}}
  - {mass: 2.7, com: [-0.025, -0.195, 0.0], inertia: {xx: 0.036692, yy: 0.005383, zz: 0.037215, xy: -0.004081, xz: 0.0, yz: 0.0}}
  - {mass: 1.7, com: [0.0, 0.0, 0.0], inertia: {xx: 0.001969, yy: 0.001969, zz: 0.002125, xy: 0.0, xz: 0.0, yz: 0.0}}
  - {mass: 1.8, com: [0.0, -0.063, 0.0], inertia: {xx: 0.003506, yy: 0.00225, zz: 0.003506, xy: 0.0, xz: 0.0, yz: 0.0}}
  - {mass: 0.3, com: [0.0, 0.0, 0.025], inertia: {xx: 0.000348, yy: 0.000348, zz: 0.000375, xy: 0.0, xz: 0.0, yz: 0.0}}
constraint:
  dependent: [q4]
  omega: {q4: "1.2 + 0.5*q2 + 0.2*sin(q2)"}
trajectory:
  q2d:
    q1: "0.3*sin(t)"
    q2: "0.5 + 0.3*sin(1.5*t)"
    q3: "0.2*cos(t) - 0.2"
    q5: "0.4*sin(2*t)"
    q6: "0.8 + 0.3*sin(t + 0.5)"
    q7: "0.5*sin(3*t)"
  lambda_d: {q4: "3 + sin(2*t)"}
  duration: 2.0
  dt: 0.001
# per-joint Kv, Kp as gains: auto computes them (docs/gains.md): one Kv = 20 for all joints
# breaks the light distal joints' sampled loops at dt = 1 ms (h Kv / Mbar_jj >= 2)
gains: {kr: 5, Kv: [62.1, 108.0, 27.4, 0.488, 0.502, 0.0105], Kp: [194.0, 337.0, 85.7, 1.53, 1.57, 0.033], Kf: 2, Gamma: 10, sigma: 1, rho: 5}
