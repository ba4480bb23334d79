# 12R spatial chain: ahcgen.flops.families.chain_yaml("spatial", 12) (the scaling study's
# family: modified DH, alternating alpha = -+pi/2, q2 dependent on q1) with a 10 s, 1 kHz
# trajectory, for the build-time and memory benchmark (benchmarks/bench_build.py).
name: chain12
gravity: [0, 0, -9.81]
kinematics:
  dh:
    convention: modified
    joints:
      - {name: q1, type: revolute, a: 0.0, alpha: 0.0, d: 0.12, offset: 0.0}
      - {name: q2, type: revolute, a: 0.09, alpha: 1.5707963267948966, d: 0.14, offset: 0.0}
      - {name: q3, type: revolute, a: 0.1, alpha: -1.5707963267948966, d: 0.16, offset: 0.0}
      - {name: q4, type: revolute, a: 0.08, alpha: 1.5707963267948966, d: 0.18, offset: 0.0}
      - {name: q5, type: revolute, a: 0.09, alpha: -1.5707963267948966, d: 0.12, offset: 0.0}
      - {name: q6, type: revolute, a: 0.1, alpha: 1.5707963267948966, d: 0.14, offset: 0.0}
      - {name: q7, type: revolute, a: 0.08, alpha: -1.5707963267948966, d: 0.16, offset: 0.0}
      - {name: q8, type: revolute, a: 0.09, alpha: 1.5707963267948966, d: 0.18, offset: 0.0}
      - {name: q9, type: revolute, a: 0.1, alpha: -1.5707963267948966, d: 0.12, offset: 0.0}
      - {name: q10, type: revolute, a: 0.08, alpha: 1.5707963267948966, d: 0.14, offset: 0.0}
      - {name: q11, type: revolute, a: 0.09, alpha: -1.5707963267948966, d: 0.16, offset: 0.0}
      - {name: q12, type: revolute, a: 0.1, alpha: 1.5707963267948966, d: 0.18, offset: 0.0}
links:
  - {mass: 4.0, com: [0.0, -0.05, 0.06], inertia: {xx: 0.016, yy: 0.02, zz: 0.012, xy: 0.0008, xz: 0.0, yz: 0.0}}
  - {mass: 3.4783, com: [0.02, -0.05, 0.06], inertia: {xx: 0.013913, yy: 0.017392, zz: 0.010435, xy: 0.000696, xz: 0.0, yz: 0.0}}
  - {mass: 3.0769, com: [0.0, -0.05, 0.06], inertia: {xx: 0.012308, yy: 0.015385, zz: 0.009231, xy: 0.000615, xz: 0.0, yz: 0.0}}
  - {mass: 2.7586, com: [0.02, -0.05, 0.06], inertia: {xx: 0.011034, yy: 0.013793, zz: 0.008276, xy: 0.000552, xz: 0.0, yz: 0.0}}
  - {mass: 2.5, com: [0.0, -0.05, 0.06], inertia: {xx: 0.01, yy: 0.0125, zz: 0.0075, xy: 0.0005, xz: 0.0, yz: 0.0}}
  - {mass: 2.2857, com: [0.02, -0.05, 0.06], inertia: {xx: 0.009143, yy: 0.011428, zz: 0.006857, xy: 0.000457, xz: 0.0, yz: 0.0}}
  - {mass: 2.1053, com: [0.0, -0.05, 0.06], inertia: {xx: 0.008421, yy: 0.010527, zz: 0.006316, xy: 0.000421, xz: 0.0, yz: 0.0}}
  - {mass: 1.9512, com: [0.02, -0.05, 0.06], inertia: {xx: 0.007805, yy: 0.009756, zz: 0.005854, xy: 0.00039, xz: 0.0, yz: 0.0}}
  - {mass: 1.8182, com: [0.0, -0.05, 0.06], inertia: {xx: 0.007273, yy: 0.009091, zz: 0.005455, xy: 0.000364, xz: 0.0, yz: 0.0}}
  - {mass: 1.7021, com: [0.02, -0.05, 0.06], inertia: {xx: 0.006808, yy: 0.008511, zz: 0.005106, xy: 0.00034, xz: 0.0, yz: 0.0}}
  - {mass: 1.6, com: [0.0, -0.05, 0.06], inertia: {xx: 0.0064, yy: 0.008, zz: 0.0048, xy: 0.00032, xz: 0.0, yz: 0.0}}
  - {mass: 1.5094, com: [0.02, -0.05, 0.06], inertia: {xx: 0.006038, yy: 0.007547, zz: 0.004528, xy: 0.000302, xz: 0.0, yz: 0.0}}
constraint:
  dependent: [q2]
  omega: {q2: "0.5*q1 + 0.2*sin(q1)"}
trajectory:
  q2d:
    q1: "0.0 + 0.3*sin(1.0*t)"
    q3: "0.2 + 0.3*sin(1.2*t)"
    q4: "0.0 + 0.3*sin(1.3*t)"
    q5: "0.1 + 0.3*sin(1.4*t)"
    q6: "0.2 + 0.3*sin(1.5*t)"
    q7: "0.0 + 0.3*sin(1.6*t)"
    q8: "0.1 + 0.3*sin(1.7*t)"
    q9: "0.2 + 0.3*sin(1.8*t)"
    q10: "0.0 + 0.3*sin(1.9*t)"
    q11: "0.1 + 0.3*sin(2.0*t)"
    q12: "0.2 + 0.3*sin(2.1*t)"
  lambda_d: {q2: "5 + sin(t)"}
  duration: 10.0
  dt: 0.001
# per-joint Kv, Kp as gains: auto computes them (docs/gains.md): one Kv = 20 for all joints
# breaks the light distal joints' sampled loops at dt = 1 ms (h Kv / Mbar_jj >= 2)
gains: {kr: 5, Kv: [53.4, 26.5, 23.9, 13.8, 11.2, 10.1, 5.18, 3.97, 1.26, 0.947, 0.0685], Kp: [45.6, 22.7, 20.4, 11.8, 9.59, 8.65, 4.42, 3.4, 1.08, 0.809, 0.0585], Kf: 2, Gamma: 10, sigma: 1, rho: 5}
