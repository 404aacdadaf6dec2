# The demo robot of config/sim.yaml, but seen through the real drivers: a SICK TiM (CoLa-B) at the
# front-left corner and a Hokuyo UTM-30LX-EW (SCIP 2.0) at the rear-right corner, both emulated on
# this machine by safetrack-sick-emulator and safetrack-hokuyo-emulator, which ray-cast the
# simulator's walk_around world from the same mounts and speak the devices' protocols over TCP.
#
#   safetrack-sick-emulator   --port 2112  --scenario walk_around --mount 0.4,0.3,0.2,45
#   safetrack-hokuyo-emulator --port 10940 --scenario walk_around --mount -0.4,-0.3,0.2,-135
#   safetrackd --config config/emulated-lidars.yaml
#
# (scripts/demo-emulated.sh does all three.) For real scanners change host/port to the devices'
# addresses; nothing else in this file is emulator-specific.
#
#            +y (left)
#             ^
#   +---------*  front_left: SICK TiM (0.4, 0.3), facing 45 deg, 270 deg, 15 Hz
#   |         |
#   |    +--> +x (forward)
#   |         |
#   *---------+
#   rear_right: Hokuyo UTM-30LX-EW (-0.4, -0.3), facing -135 deg, 270 deg, 40 Hz
#
# No simulation section: nothing in the daemon is simulated. The robot stands still in
# walk_around, so odometry is off and the base is declared fixed (robot.mobile: false; the daemon
# states the assumption in its log and in health).
# Keys left out keep their defaults (config/safetrack.yaml lists them all).
robot_id: "emulated_demo"
robot: {mobile: false}

sensors:
  - name: front_left
    type: sick
    rate_hz: 15           # the TiM's scan rate; the sensor thread polls the socket at this rate
    deadline_ms: 200
    mount: {x_m: 0.4, y_m: 0.3, z_m: 0.2, yaw_deg: 45}
    sick:
      host: 127.0.0.1
      port: 2112          # CoLa-B
      protocol: cola_b
      family: tim
      max_beams: 811      # TiM 270 deg at 1/3 deg
      scan_timeout_s: 0.5
      reconnect_min_s: 0.1
      reconnect_max_s: 1.0
      preprocess: {min_range_m: 0.05, max_range_m: 20}
  - name: rear_right
    type: hokuyo
    rate_hz: 40           # 2400 rpm
    deadline_ms: 200
    mount: {x_m: -0.4, y_m: -0.3, z_m: 0.2, yaw_deg: -135}
    hokuyo:
      host: 127.0.0.1     # numeric IPv4 only
      port: 10940
      stall_timeout_s: 0.2
      backoff_initial_s: 0.1
      backoff_max_s: 1.0
      preprocess: {min_range_m: 0.05, max_range_m: 20}

inputs:
  odometry: {enabled: false}
