# planar3 (examples/planar3.yaml) with joint friction and rotor inertia: viscous Fv,
# Coulomb Fc and armature Ia per joint, adapted by every controller as extra base
# parameters (docs/theory.md, "Friction and rotor inertia").  The last link slides on
# the wall x = 0.95 m; q3 = Omega(q1, q2) as in planar3.
name: planar3_friction
gravity: [0, -9.81, 0]
kinematics:
  dh:
    convention: modified
    joints:
      - {name: q1, type: revolute, a: 0.0, alpha: 0.0, d: 0.0, offset: 0.0}
      - {name: q2, type: revolute, a: 0.5, alpha: 0.0, d: 0.0, offset: 0.0}
      - {name: q3, type: revolute, a: 0.4, alpha: 0.0, d: 0.0, offset: 0.0}
links:
  # slender rods along x of their link frame, COM mid-link, small xx so I is physical
  - {mass: 3.0, com: [0.25, 0, 0], inertia: {xx: 0.002, yy: 0.0625, zz: 0.0625, xy: 0, xz: 0, yz: 0}}
  - {mass: 2.0, com: [0.2, 0, 0], inertia: {xx: 0.001, yy: 0.026667, zz: 0.026667, xy: 0, xz: 0, yz: 0}}
  - {mass: 1.0, com: [0.15, 0, 0], inertia: {xx: 0.0005, yy: 0.0075, zz: 0.0075, xy: 0, xz: 0, yz: 0}}
constraint:
  dependent: [q3]
  omega: {q3: "acos((0.95 - 0.5*cos(q1) - 0.4*cos(q1 + q2))/0.3) - q1 - q2"}
trajectory:
  q2d:
    q1: "0.6 + 0.2*sin(0.5*t) + 0.05*sin(1.3*t)"
    q2: "-0.9 + 0.25*sin(0.7*t + 0.5) + 0.05*cos(1.9*t)"
  lambda_d: {q3: "5 + sin(t)"}
  duration: 10.0
  dt: 0.001
# Gamma 0.2 (faster adaptation than planar3's 10): the closed loop from a 0.5 x estimate of
# every parameter reaches 0.5 % of the initial error in 4 s (tests/test_friction.py).
gains: {kr: 5, Kv: 20, Kp: 100, Kf: 2, Gamma: 0.2, sigma: 1, rho: 5}
# per joint: viscous Fv (N m s/rad), Coulomb Fc (N m), armature Ia (kg m^2, the rotor
# inertia reflected through the gear, added to M's diagonal)
joints:
  q1: {viscous: 0.8, coulomb: 1.5, armature: 0.05}
  q2: {viscous: 0.5, coulomb: 1.0, armature: 0.03}
  q3: {viscous: 0.3, coulomb: 0.5, armature: 0.01}
# Coulomb friction as Fc tanh(dq / 0.05): the exact sign switches inside a control tick,
# which the zero-order hold cannot follow (V then rises on the ticks of a velocity reversal)
friction: {coulomb_smoothing: 0.05}
