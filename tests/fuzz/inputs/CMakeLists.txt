# The DDS input validation of safetrackd's input thread (daemon/safetrackd/inputs.cpp),
# fuzz_inputs.cpp. inputs.cpp is compiled into the target: the daemon library around it (DDS
# endpoints, sensors, threads) is not needed.
safetrack_add_fuzz_target(fuzz_inputs
  SOURCES fuzz_inputs.cpp ${PROJECT_SOURCE_DIR}/daemon/safetrackd/inputs.cpp
  INCLUDES ${PROJECT_SOURCE_DIR}/daemon/safetrackd
  LIBS safetrack_core safetrack_ipc_dds safetrack_ipc_can safetrack_driver_common
       safetrack_robot_urdf fmt::fmt
  DEFINITIONS SAFETRACK_FUZZ_URDF="${PROJECT_SOURCE_DIR}/config/robot/demo_manipulator.urdf"
  REPLAY corpus crashes
  LABELS daemon)
