# ur6 (ur6.yaml: a UR5-like 6R arm, wrist_2 geared to wrist_1 by a cam law) with joint
# friction and rotor inertia of a UR-class arm: viscous Fv (N m s/rad), Coulomb Fc (N m)
# and armature Ia (kg m^2, the motor rotor reflected through the harmonic drive, added to
# M's diagonal).  Every controller adapts them as extra base parameters (docs/theory.md,
# "Friction and rotor inertia").
name: ur6_friction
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
joints:
  shoulder_pan: {viscous: 1.5, coulomb: 4.0, armature: 0.4}
  shoulder_lift: {viscous: 1.5, coulomb: 4.0, armature: 0.4}
  elbow: {viscous: 1.0, coulomb: 3.0, armature: 0.2}
  wrist_1: {viscous: 0.3, coulomb: 1.0, armature: 0.05}
  wrist_2: {viscous: 0.3, coulomb: 1.0, armature: 0.05}
  wrist_3: {viscous: 0.2, coulomb: 0.8, armature: 0.05}
# Coulomb as Fc tanh(dq / 0.05) (the exact sign switches inside a control tick)
friction: {coulomb_smoothing: 0.05}
# The armature raises the wrists' Mbar_jj from 1e-4 to about 0.05 kg m^2, so the wrist
# velocity loops take far larger gains than in ur6.yaml (Kv h / Mbar_jj < 2, docs/simulate.md)
gains: {kr: 5, Kv: [20, 20, 20, 10, 5], Kp: [100, 100, 100, 50, 25], Kf: 2, Gamma: 0.1, sigma: 1, rho: 5}
