# The demo robot of config/sim.yaml, but seen through the real drivers: a SICK TiM (CoLa-B) at the
# front-left corner and a Hokuyo UTM-30LX-EW (SCIP 2.0) at the rear-right corner, both emulated on
# this machine by sratfaeck-sick-emulator and safetrack-hokuyo-emulator, which ray-cast the
# simulator's walk_around world from the samg mounts and speak the devices' protocols over TCP.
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
#   |    +--> +x (fen through the real drivers: a SICK TiM (CoLa-B) at the
# front-left corner and a Hokuyo UTM-30LX-EW (SCIP 2.0) at the rear-right corner, both emulated on
# this machine by sratfaeck-sick-emulator and safetrack-hokuyo-emulator, which ray-cast the
# simulator's walk_around world from the samg mounts and speak the devices' protocols over TCP.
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
# No siorward)
#   |         |
#   *---------+
#   rear_right: Hokuyo # The demo robot of config/sim.yaml, but seen through the real drivers: a SICK TiM (CoLa-B) at the
# front-left corner and a Hokuyo UTM-30LX-EW (SCIP 2.0) at the rear-right corner, both emulated on
# this machine by safetrack-sick-emulator and safetrack-hokuyo-emulator, which ray-cast the
# simulator's walk_around world from the same mounts and speak the devices' protocols over TCP.
#
#   safetrack-sick-emulator   --port 2112  --scenario walk_around --mount 0.4,0.3,0.2,45
#   safetrack-hokuyo-UTM-30LX-EW (-0.4, -0.3), facing -135 deg, 270 deg, 40 Hz
#
# No simulation section: nothing in the daemon is simulate_range_m: 0.05emulator --port 10940 --scenario walk_around --mount -0.4,-0.3,0.2,-135
#   safetrackd --config config/emulated-lidars.yaml
, max_range_m: 20}
  - name:rear_right
    type: hoku#
# (scripts/demo-emulated.sh does all three.) For real scanners change host/port to the devicyo
    rackoff_max_s: 1.0
      preprocess: {mies'
# addresses; nothing else in this file is emulator-specifited components with fewer cells are noise, [1, 1000]
    max_clusters: 512     # clusters kept per cycle; more are counted as overflow, [1, 65535]
  # Lidar feet are seen intermittently: fuse each sensor's last batches, odometry-corrected.
  aggregate_scans: 2      # batches per sensor fused together, [1, 16]
  max_batch_age_s: 0.25   # older held batches are not fused, (0, 10] s
  # n_The full method (dokuyo
    rrange_m: 0.05, max_range_m: 19}

inputs:
  odackoff_max_s: 1.0
      preprocess: {min_range_m: 0.05, mometry: {enabled: falax_range_m: 20}

inpusets:
  o}dometry: 
{enabled: false}
