# The simulated demo robot of config/sim.yaml (two corner lidars) plus two rear Kinect depth
# cameras, each replaying a fakenect recording rendered from the same simulated world
# (safetrack-fakenect-record). scripts/demo-depth.sh [SECONDS] writes the recordings into
# out/depth/ and runs it:
#
#   safetrack-fakenect-record --config config/sim-depth.yaml --seconds 32
#   PATH=<dir of safetrack-kinect-pump>:$PATH safetrackd --config config/sim-depth.yaml
#
# fakenect serves one recording per process, so each camera is replayed by its own pump process
# (kinect.replay_path; docs/drivers/kinect.md). The cameras sit where the demo URDF has them at
# its home pose: 0.59 m up at the rear corners, facing back-left (150 deg) and back-right
# (-150 deg), level, 1 cm in front of the camera body. Their frames are self-filtered against
# that URDF at the home pose.
#
#            +y (left)
#             ^
#  rear_left_cam (-0.39, 0.24), facing 150 deg
#      \ +----------*  front_left lidar (0.4, 0.3), facing 45 deg
#        |          |
#        |    +-->  +x (forward)
#        |          |
#      / *----------+
#  rear_right_cam (-0.39, -0.24), facing -150 deg; rear_right lidar (-0.4, -0.3), facing -135 deg
#
# Keys left out keep their defaults (config/safetrack.yaml lists them all).
robot_id: "sim_depth_demo"
urdf: "robot/demo_manipulator.urdf"

sensors:
  - name: front_left
    type: sim_lidar
    rate_hz: 15
    mount: {x_m: 0.4, y_m: 0.3, z_m: 0.2, yaw_deg: 45}
    sim_lidar: {fov_deg: 270, beams: 541, max_range_m: 20, range_noise_m: 0.01}
  - name: rear_right
    type: sim_lidar
    rate_hz: 15
    mount: {x_m: -0.4, y_m: -0.3, z_m: 0.2, yaw_deg: -135}
    sim_lidar: {fov_deg: 270, beams: 541, max_range_m: 20, range_noise_m: 0.01}
  - name: rear_left_cam
    type: kinect
    rate_hz: 10
    deadline_ms: 500
    mount: {x_m: -0.389, y_m: 0.2425, z_m: 0.59, yaw_deg: 150}
    kinect:
      pitch_deg: 0
      replay_path: "out/depth/rear_left_cam"
  - name: rear_right_cam
    type: kinect
    rate_hz: 10
    deadline_ms: 500
    mount: {x_m: -0.389, y_m: -0.2425, z_m: 0.59, yaw_deg: -150}
    kinect:
      pitch_deg: 0
      replay_path: "out/depth/rear_right_cam"

inputs:
  odometry: {enabled: true, source: sim}

simulation:
  scenario: walk_around   # a person walks round the still robot, behind it through both cameras
  seed: 1
  duration_s: 0           # run until stopped (the demo script sets a duration)
