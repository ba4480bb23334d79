# The Panda draws an 8 cm circle on the table (z = 0.45 m) with the tool vertical.
name: panda_circle
kinematics:
  urdf: {file: panda.urdf, root: panda_link0, tip: tool}
constraint:
  dependent: [panda_joint4]
  surface: {frame: tool, point: [0, 0, 0], phi: ["z - 0.45"]}
trajectory:
  task:
    position: {x: "0.38 + 0.08*cos(0.6*t)", y: "0.08*sin(0.6*t)", z: "0.45"}
    orientation: {rpy: [pi, 0, 0]}
    posture: {panda_joint3: 0}
  lambda_d: ["10"]
  duration: 10.0
  dt: 0.001
gains: {auto: {bandwidth: 40}, Kf: 2, sigma: 1}
friction: {from_urdf: false}
