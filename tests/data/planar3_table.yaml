# A planar 3R arm whose tip presses down on a table y = -0.085 m, with the middle joint q2
# dependent (neither the first nor the last joint): the robot-order X of (2.2) and the
# [q1; q2]-order rows of the generated X(q) differ here in every row
# (tests/test_mujoco_start.py).
name: planar3_table
gravity: [0, -9.81, 0]
kinematics:
  dh:
    convention: modified
    joints:
      - {name: q1, type: revolute, a: 0.0, alpha: 0.0, d: 0.0, offset: 0.0}
      - {name: q2, type: revolute, a: 0.5, alpha: 0.0, d: 0.0, offset: 0.0}
      - {name: q3, type: revolute, a: 0.4, alpha: 0.0, d: 0.0, offset: 0.0}
links:
  - {mass: 3.0, com: [0.25, 0, 0], inertia: {xx: 0.002, yy: 0.0625, zz: 0.0625, xy: 0, xz: 0, yz: 0}}
  - {mass: 2.0, com: [0.2, 0, 0], inertia: {xx: 0.001, yy: 0.026667, zz: 0.026667, xy: 0, xz: 0, yz: 0}}
  - {mass: 1.0, com: [0.15, 0, 0], inertia: {xx: 0.0005, yy: 0.0075, zz: 0.0075, xy: 0, xz: 0, yz: 0}}
constraint:
  dependent: [q2]
  surface:
    frame: q3
    point: [0.3, 0, 0]
    phi: ["y + 0.085"]
    guess: {q2: -1.6}
trajectory:
  q2d:
    q1: "1.0 + 0.1*sin(0.8*t)"
    q3: "-0.6 + 0.15*sin(0.6*t + 0.3)"
  lambda_d: {q2: "2 + 0.5*sin(t)"}
  duration: 2.0
  dt: 0.001
gains: {kr: 5, Kv: 20, Kp: 100, Kf: 2, Gamma: 10, sigma: 1, rho: 5}
