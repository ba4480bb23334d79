# The Franka Emika Panda arm (panda.urdf, written from its published kinematic and
# inertial data) pressing the ball tip of its tool with 10 N on a horizontal table at z = 0.45 m.
#
# Numbers behind the choices (checked with Pinocchio on panda.urdf):
# * At Franka's "ready" configuration q = (0, -pi/4, 0, -3pi/4, 0, pi/2, pi/4) the frame
#   `tool` is at (0.3069, 0, 0.4869) m pointing straight down (flange at z = 0.5903 m).
#   The table is put 37 mm lower, z = 0.45 m; on it, at t = 0, panda_joint4 = -2.4424 rad.
# * Dependent joint panda_joint4 (elbow): along the whole 10 s trajectory below,
#   |d z / d q4| >= 0.429 m/rad (with panda_joint2 dependent instead it drops to 0.273),
#   and q4 stays in [-2.525, -2.367] rad, well inside its limits [-3.0718, -0.0698].
# * Reduced inertia Mbar = X' M X along the trajectory, diagonal, smallest values
#   (joints 1, 2, 3, 5, 6, 7): 0.516, 0.978, 0.832, 0.0378, 0.0371, 0.00668 kg m^2.  One Kv
#   for all joints would have to respect the wrist: Kv = 20 gives Kv h / Mbar_77 = 3 at
#   h = 1 ms, beyond the sampling limit 2 (the build refuses it, docs/gains.md).
# * gains: auto computes per-joint Kv, Kp (critically damped at 40 rad/s at each joint's
#   lightest configuration), kr, rho and a per-parameter Gamma from Mbar along this
#   trajectory; Kf and sigma are written here.  `ahcgen build` prints the resulting
#   sampled-loop ratios (max h Kv_jj / Mbar_jj = 0.06; coupled through Mbar 0.23).
name: panda
gravity: [0, 0, -9.81]
kinematics:
  urdf: {file: panda.urdf, root: panda_link0, tip: tool}
constraint:
  dependent: [panda_joint4]
  surface:
    frame: tool
    point: [0, 0, 0]
    phi: ["z - 0.45"]
    guess: {panda_joint4: -2.44}
trajectory:
  q2d:
    panda_joint1: "0.2*sin(0.5*t)"
    panda_joint2: "-0.7854 + 0.1*sin(0.6*t)"
    panda_joint3: "0.15*sin(0.7*t)"
    panda_joint5: "0.2*sin(0.8*t)"
    panda_joint6: "1.5708 + 0.15*sin(0.9*t + 0.3)"
    panda_joint7: "0.7854 + 0.3*sin(t)"
  lambda_d: {panda_joint4: "10"}
  duration: 10.0
  dt: 0.001
gains: {auto: {bandwidth: 40}, Kf: 2, sigma: 1}
# The URDF's <dynamics damping friction> would be read as viscous and Coulomb friction
# (docs/theory.md, "Friction and rotor inertia"); this example keeps the rigid model (with
# the URDF's friction, the earlier hand-tuned gains reached only 6 % (Lagrange) of the
# initial error in 10 s).
friction: {from_urdf: false}
