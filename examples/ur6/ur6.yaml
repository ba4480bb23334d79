# UR5-like 6R industrial arm from ur6.urdf.  Constraint: the wrist-2 joint is geared to
# wrist-1 by a smooth monotone cam law (dOmega/dwrist_1 = 0.5 + 0.2 cos(wrist_1) > 0),
# holding wrist_2 near pi/2, away from the wrist singularity (wrist_2 = 0, pi).
name: ur6
gravity: [0, 0, -9.81]
kinematics:
  urdf: {file: ur6.urdf, root: base_link, tip: tool0}
constraint:
  dependent: [wrist_2]
  omega: {wrist_2: "0.5*wrist_1 + 0.2*sin(wrist_1) + 2.5"}
trajectory:
  q2d:
    shoulder_pan: "0.4*sin(0.5*t)"
    shoulder_lift: "-1.0 + 0.3*sin(0.7*t)"
    elbow: "1.5 + 0.3*sin(0.6*t + 0.4)"
    wrist_1: "-1.57 + 0.4*sin(0.8*t)"
    wrist_3: "0.5*sin(0.9*t)"
  lambda_d: {wrist_2: "2 + 0.5*sin(t)"}
  duration: 10.0
  dt: 0.001
# Per-joint Kv, Kp: the velocity loop of a zero-order-held controller at period h is stable
# only while Kv h / Mbar_jj < 2; the wrist joints have Mbar_jj down to 1.3e-4 kg m^2, so
# their gains are scaled to their inertia (see docs/simulate.md).
gains: {kr: 5, Kv: [20, 20, 20, 2, 0.1], Kp: [100, 100, 100, 10, 0.5], Kf: 2, Gamma: 10, sigma: 1, rho: 5}
