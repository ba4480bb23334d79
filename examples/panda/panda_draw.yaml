# The Panda draws on the table (z = 0.45 m) with the tool vertical and 10 N: one turn of a
# 6 cm circle, then the word "ahc" in one stroke.  The path is a CSV of sampled positions
# (t, x, y, z), written by make_panda_draw.py; panda_circle.yaml gives a circle as
# expressions in t instead.  The build solves the joints' path (docs/surfaces.md).
name: panda_draw
kinematics:
  urdf: {file: panda.urdf, root: panda_link0, tip: tool}
constraint:
  dependent: [panda_joint4]
  surface: {frame: tool, phi: ["z - 0.45"]}   # phi > 0 above the table
trajectory:
  task:
    file: panda_draw.csv
    orientation: {rpy: [pi, 0, 0]}             # the tool's z axis straight down
    posture: {panda_joint3: 0}                 # the arm's redundancy: joint 3 held at 0
  lambda_d: ["10"]                             # newtons, per surface equation
  dt: 0.001                                    # duration: the file's
gains: {auto: {bandwidth: 40}, Kf: 2, sigma: 1}
friction: {from_urdf: false}
