# SCARA-like R R P R arm (standard DH), the tool tip pressing on the tilted plane
# z = 0.1 + 0.1*x (base frame, metres).  Tip: x = 0.35 cos q1 + 0.25 cos(q1+q2),
# z = 0.4 - q3 - 0.1 (alpha2 = pi points z2 down, so the quill q3 extends downward);
# on the plane: q3 = 0.2 - 0.1*x.
name: scara4
gravity: [0, 0, -9.81]
kinematics:
  dh:
    convention: standard
    joints:
      - {name: q1, type: revolute, a: 0.35, alpha: 0.0, d: 0.4, offset: 0.0}
      - {name: q2, type: revolute, a: 0.25, alpha: 3.141592653589793, d: 0.0, offset: 0.0}
      - {name: q3, type: prismatic, a: 0.0, alpha: 0.0, theta: 0.0, offset: 0.0}
      - {name: q4, type: revolute, a: 0.0, alpha: 0.0, d: 0.1, offset: 0.0}
links:
  # standard DH: link i's com and inertia in DH frame i (at the distal end of link i)
  - {mass: 5.0, com: [-0.175, 0, 0], inertia: {xx: 0.01, yy: 0.051042, zz: 0.051042, xy: 0, xz: 0, yz: 0}}
  - {mass: 3.0, com: [-0.125, 0, 0], inertia: {xx: 0.005, yy: 0.015625, zz: 0.015625, xy: 0, xz: 0, yz: 0}}
  - {mass: 1.0, com: [0, 0, -0.15], inertia: {xx: 0.0075, yy: 0.0075, zz: 0.0002, xy: 0, xz: 0, yz: 0}}
  - {mass: 1.0, com: [0, 0, -0.05], inertia: {xx: 0.001458, yy: 0.001458, zz: 0.00125, xy: 0, xz: 0, yz: 0}}
constraint:
  dependent: [q3]
  omega: {q3: "0.2 - 0.035*cos(q1) - 0.025*cos(q1 + q2)"}
trajectory:
  q2d:
    q1: "0.3 + 0.5*sin(0.5*t)"
    q2: "1.2 + 0.4*sin(0.7*t + 0.3)"
    q4: "0.5*sin(t)"
  lambda_d: {q3: "10 + 2*sin(t)"}
  duration: 10.0
  dt: 0.001
# Per-joint Kv, Kp: the velocity loop of a zero-order-held controller at period h is stable
# only while Kv h / Mbar_jj < 2; the tool roll q4 has Mbar_44 = 1.3e-3 kg m^2, so its gains
# are scaled to its inertia (see docs/simulate.md).
gains: {kr: 5, Kv: [20, 20, 1], Kp: [100, 100, 5], Kf: 2, Gamma: 10, sigma: 1, rho: 5}
