# safetrack reference configuration: every key, set to its default, with what it means.
# Copy this file to /etc/safetrack/safetrack.yaml and adapt it to your robot; keys you leave out
# keep these defaults. The daemon validates the whole file before starting and reports every
# problem (unknown keys, wrong types, values out of range, ...) with its line and column.
# Full parameter table: docs/CONFIG.md (or `safetrackd --print-config-schema`).
#
# Units are in the key names: _m metres, _deg degrees, _hz hertz, _ms milliseconds, _s seconds.
# Frames: the robot base frame has x forward, y left, z up; yaw is counter-clockwise.

# Identifies this robot in DDS topics, shared-memory names and logs. [A-Za-z0-9_-]{1,63}
robot_id: "demo"

# Robot model (URDF) for the self-filter. "" = none. A relative path is relative to this file.
urdf: ""

dds:
  domain_id: 0            # DDS domain of every topic, 0..232

logging:
  level: info             # trace | debug | info | warn | error | critical
  sink: auto              # auto: journal when started by systemd, else console | console | journal

realtime:
  lock_memory: true       # mlockall() at start-up so no page faults hit the loops; failure = warning

fusion:
  rate_hz: 20             # fusion loop rate, (0, 200] Hz
  thread:                 # scheduling of the fusion thread
    policy: other         # other (time-sharing) | fifo | rr (real-time: needs CAP_SYS_NICE)
    priority: 0           # 0 for other; 1..99 for fifo/rr
    cpus: []              # CPUs the thread may run on, e.g. [1]; [] = any
  # A fusion heartbeat older than this stops the systemd watchdog pings (then systemd restarts
  # the daemon after WatchdogSec). Must exceed the fusion period 1000/rate_hz.
  watchdog_stall_ms: 500
  grid:                   # robot-centred occupancy grid
    size_m: 16            # side of the square grid, [1, 200] m
    resolution_m: 0.1     # cell side, [0.01, 1] m
    floor_height_m: 0.05  # points at or below this height are floor, [-1, 1] m
    ceiling_height_m: 2   # points at or above this height are ceiling, [0.1, 10] m; > floor
  clustering:
    min_cells: 1          # connected components with fewer cells are noise, [1, 1000]
    max_clusters: 512     # clusters kept per cycle; more are counted as overflow, [1, 65535]
  tracking:
    max_tracks: 256       # tracks kept; more are counted as overflow, [1, 65535]
    gate_m: 0.8           # largest centroid distance for an association, (0, 10] m
    confirm_hits: 3       # consecutive hits to confirm a track, [1, 100]
    delete_after_misses: 5  # consecutive misses to delete a track, [1, 1000]
    alpha: 0.6            # position gain of the alpha-beta filter, (0, 1]
    beta: 0.08            # velocity gain of the alpha-beta filter, [0, 1]
    moving_enter_mps: 0.3   # speed above which a track counts as moving, [0, 10] m/s
    moving_leave_mps: 0.15  # speed below which it counts as stationary again; <= enter

# The sensors to fuse: 1 to 8 entries. name and type are required.
sensors:
  - name: front           # unique, [a-z0-9_]{1,31}
    type: sim_lidar       # sim_lidar (the built-in simulated 2D lidar)
    rate_hz: 15           # expected batch rate, (0, 100] Hz
    deadline_ms: 200      # no valid batch for this long = stale; must exceed 1000/rate_hz
    required: true        # a stale required sensor makes the safety output fail-safe
    mount:                # sensor pose in the robot base frame
      x_m: 0              # forward, [-20, 20] m
      y_m: 0              # left, [-20, 20] m
      z_m: 0.2            # height above the floor, [-5, 5] m
      yaw_deg: 0          # heading, counter-clockwise from forward, [-360, 360] deg
    ring:                 # shared-memory ring from the sensor thread to the fusion thread
      capacity: 16        # slots, a power of two in [2, 1024]
      slot_bytes: 32768   # bytes per slot, [256, 1048576]; must hold the sensor's largest batch
    thread:               # scheduling of this sensor's thread (as fusion.thread)
      policy: other
      priority: 0
      cpus: []
    sim_lidar:            # settings of type sim_lidar; a block of another type is an error
      fov_deg: 270        # field of view centred on the heading, (0, 360] deg
      beams: 541          # beams per scan, [2, 4000]
      max_range_m: 20     # (0, 100] m
      range_noise_m: 0.01 # standard deviation of the range noise, [0, 1] m

inputs:
  odometry:               # robot motion, for ego-motion compensation
    enabled: true         # false: the robot is assumed stationary
    source: sim           # sim (built-in simulator) | dds (topic from the robot)
    deadline_ms: 200      # no odometry for this long = stale = fail-safe
  joint_states:
    enabled: false        # false: the arm is assumed at its home pose
    deadline_ms: 200
  plan:
    enabled: false        # false: the current velocity is assumed held
    deadline_ms: 500

# The built-in simulator. Required when a sensor has a sim_* type or odometry.source is sim;
# leave the whole section out on a real robot.
simulation:
  scenario: walk_around   # walk_around | crossing | static_only
  seed: 1                 # random seed: same seed, same run
  duration_s: 0           # 0 = run forever; otherwise the daemon stops itself after this long

# For tests only: leave at 0 on a robot.
fault_injection:
  fusion_stall_after_s: 0 # > 0: the fusion loop stops beating after this long (watchdog test)
  silence_sensor: ""      # a sensor name: it stops delivering after silence_sensor_after_s (lost-sensor test)
  silence_sensor_after_s: 0
