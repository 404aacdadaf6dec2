# safetrackd for safetrack-replay --realtime: a recording's LaserScan served by the SICK protocol
# emulator on 127.0.0.1 (a TiM layout with the scan's own beams, increment and rate) and its
# odometry over DDS, at the recorded timing. Set up here for the shared leg_tracker recording
# (docs/EVALUATION.md, "Real recordings"): 768 beams over 270 deg at 7.5 Hz, 11 m, the laser at
# the wheelchair's front-left corner (base_link -> left_laser from the bag's /tf; the height is
# safetrack's default 0.2 m above the floor).
#
#   safetrackd --config config/replay-sick.yaml &
#   safetrack-echo --topic tracks --robot-id replay > daemon-tracks.jsonl &
#   safetrack-replay --bag BAG --scan-topic /scan --odom-topic /odom --realtime \
#       --port 2112 --robot-id replay --time-map time-map.jsonl
#   safetrack-eval --rosbag BAG --mount-from-tf --tracks daemon-tracks.jsonl --time-map time-map.jsonl
#
# Keys left out keep their defaults (config/safetrack.yaml lists them all).
robot_id: "replay"

sensors:
  - name: left_laser
    type: sick
    rate_hz: 7.5          # the recording's scan rate
    deadline_ms: 400      # three scan periods
    mount: {x_m: 0.8503, y_m: 0.2352, z_m: 0.2, yaw_deg: 42.1}
    sick:
      host: 127.0.0.1
      port: 2112          # CoLa-B
      protocol: cola_b
      family: tim
      max_beams: 811
      first_scan_timeout_s: 30   # the replay may be started after the daemon
      scan_timeout_s: 1.0
      reconnect_min_s: 0.1
      reconnect_max_s: 1.0
      preprocess: {min_range_m: 0.05, max_range_m: 11}

inputs:
  odometry: {enabled: true, source: dds, deadline_ms: 200}
