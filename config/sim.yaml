# The built-in simulated demo robot: a 0.8 m x 0.6 m platform with two 270 deg lidars at
# opposite corners, which together see all around it, in the crossing scenario
# (scripts/demo.sh SECONDS SCENARIO runs another one).
#
#   safetrackd --config config/sim.yaml
#
#            +y (left)
#             ^
#   +---------*  front_left (0.4, 0.3), facing 45 deg
#   |         |
#   |    +--> +x (forward)
#   |         |
#   *---------+
#   rear_right (-0.4, -0.3), facing -135 deg
#
# Keys left out keep their defaults (config/safetrack.yaml lists them all).
robot_id: "sim_demo"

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

inputs:
  odometry: {enabled: true, source: sim}
  plan: {enabled: true, source: sim}   # the simulated robot's scripted motion is its plan

simulation:
  scenario: crossing      # the robot drives; a person crosses 0.5 m ahead: SLOW, then STOP
  seed: 1
  duration_s: 0           # run until stopped (the demo script may set a duration)
