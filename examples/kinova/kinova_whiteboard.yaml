# A Kinova Jaco2 (6 joints, kinova.urdf) wipes a figure-8 on a whiteboard, the vertical
# plane x = 0.40 m in front of it, with the hand's axis perpendicular to the board and 8 N
# of pressure.  The build solves the joints' path and picks the dependent joint itself
# (dependent: auto prints the ranking; docs/surfaces.md).
name: kinova_whiteboard
kinematics:
  urdf: {file: kinova.urdf, root: base, tip: j2s6s200_end_effector}
constraint:
  dependent: auto
  surface: {frame: j2s6s200_end_effector, phi: ["0.40 - x"]}   # phi > 0 on the robot's side
trajectory:
  task:
    position: {x: "0.40", y: "0.12*sin(0.5*t)", z: "0.45 + 0.06*sin(t)"}   # a figure-8
    orientation: {rpy: [0, 0, 0]}      # the hand (its frame's x axis) along +x, into the board
    posture: {j2s6s200_joint_1: 4.8, j2s6s200_joint_2: 2.9, j2s6s200_joint_3: 1.0,
              j2s6s200_joint_4: 4.2, j2s6s200_joint_5: 1.4, j2s6s200_joint_6: 1.3}
  lambda_d: ["8"]
  duration: 12.566
  dt: 0.001
gains: {auto: {bandwidth: 30}, Kf: 2, sigma: 1}
friction: {from_urdf: false}
