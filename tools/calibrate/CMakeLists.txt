# safetrack-calibrate: extrinsic calibration of a config's depth cameras with the arm as target
# (drivers/calibration), on the simulated robot; writes the report the daemon's start-up check
# reads and a config/URDF fragment. safetrack-calibration-eval: the accuracy and timing table of
# docs/CALIBRATION.md (seeded trials, ICP vs GICP, 1 vs 5 poses).
add_library(safetrack_calibrate_cli STATIC camera_setup.cpp)
target_include_directories(safetrack_calibrate_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(safetrack_calibrate_cli PUBLIC safetrack_calibration safetrack_daemon_support
                                                     safetrack_robot_urdf)
safetrack_target_defaults(safetrack_calibrate_cli)

add_executable(safetrack-calibrate main.cpp)
target_link_libraries(safetrack-calibrate PRIVATE safetrack_calibrate_cli CLI11::CLI11)
safetrack_target_defaults(safetrack-calibrate)

add_executable(safetrack-calibration-eval eval.cpp)
target_link_libraries(safetrack-calibration-eval PRIVATE safetrack_calibrate_cli CLI11::CLI11)
safetrack_target_defaults(safetrack-calibration-eval)

install(TARGETS safetrack-calibrate safetrack-calibration-eval RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
