# The 6R arm of ur6.urdf grinds the tilted plane z = 0.35 - 0.15 x + 0.1 y along a raster
# of waypoints, its tool axis (tool0's z) perpendicular to the plane, pressing with 15 N.
# Each segment is traversed from rest to rest within the speed and acceleration below.
name: ur6_grind
kinematics:
  urdf: {file: ur6.urdf, root: base_link, tip: tool0}
constraint:
  dependent: [shoulder_lift]
  surface: {frame: tool0, phi: ["(z + 0.15*x - 0.1*y - 0.35)/sqrt(1.0325)"]}   # unit gradient
trajectory:
  task:
    waypoints: [[0.35, -0.1, 0.2875], [0.35, 0.1, 0.3075], [0.40, 0.1, 0.30], [0.40, -0.1, 0.28],
                [0.45, -0.1, 0.2725], [0.45, 0.1, 0.2925]]
    speed: 0.1     # m/s
    accel: 0.5     # m/s^2
    orientation: {rpy: ["atan2(-0.1, -sqrt(1.0225))", "atan(0.15)", 0]}   # tool0's z = -normal
    posture: {shoulder_pan: 0, shoulder_lift: -1.0, elbow: 1.5, wrist_1: -2.0, wrist_2: -1.57, wrist_3: 0}
  lambda_d: ["15"]
  dt: 0.001        # duration: the waypoints' (17.3 s)
gains: {auto: {bandwidth: 20}, Kf: 2, sigma: 1}
