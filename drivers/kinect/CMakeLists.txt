# The Kinect v1 depth camera as a daemon sensor (docs/drivers/kinect.md): its config block
# (safetrack_kinect_params, header-only, for the config loader), the driver (libfreenect ->
# self-filter -> reduced cells -> close-range link distance, safetrack_driver_kinect_sensor) and safetrack-kinect-pump, the
# child process that replays one fakenect recording for the driver.
add_library(safetrack_kinect_params INTERFACE)
target_include_directories(safetrack_kinect_params INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(safetrack_kinect_params INTERFACE safetrack_driver_depth)

add_library(safetrack_driver_kinect_sensor src/kinect_driver.cpp)
target_link_libraries(safetrack_driver_kinect_sensor
  PUBLIC safetrack_kinect_params safetrack_driver_kinect safetrack_driver_depth
         safetrack_depth3d safetrack_driver_common
  PRIVATE safetrack_robot_urdf)
safetrack_target_defaults(safetrack_driver_kinect_sensor)

add_executable(safetrack-kinect-pump src/kinect_pump_main.cpp)
target_link_libraries(safetrack-kinect-pump PRIVATE safetrack_driver_kinect_sensor)
safetrack_target_defaults(safetrack-kinect-pump)
install(TARGETS safetrack-kinect-pump RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
