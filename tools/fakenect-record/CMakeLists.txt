# safetrack-fakenect-record: fakenect recordings of simulated depth frames for every replayed
# kinect sensor of a daemon config (scripts/demo-depth.sh, tests/integration).
add_executable(safetrack-fakenect-record main.cpp)
target_link_libraries(safetrack-fakenect-record PRIVATE
  safetrack_daemon_support safetrack_driver_kinect_sensor safetrack_depth_sim safetrack_driver_sim
  safetrack_robot_urdf
  CLI11::CLI11)
safetrack_target_defaults(safetrack-fakenect-record)
