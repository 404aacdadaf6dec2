# Extrinsic calibration (drivers/calibration): temporal median, camera frames and mount form,
# the visible reference cloud, GICP convergence from 10 cm / 10 deg initial errors on the
# simulated demo robot, and each refusal. Label core.
add_executable(calibration_tests calibration_test.cpp)
target_link_libraries(calibration_tests PRIVATE safetrack_calibration safetrack_robot_urdf
                                                GTest::gtest_main)
target_compile_definitions(calibration_tests PRIVATE
  SAFETRACK_DEMO_URDF="${PROJECT_SOURCE_DIR}/config/robot/demo_manipulator.urdf")
safetrack_target_defaults(calibration_tests)
gtest_discover_tests(calibration_tests PROPERTIES LABELS calibration)

# safetrack-calibrate end to end on config/sim-depth.yaml (a real process, its report files).
add_executable(calibrate_tool_tests calibrate_tool_test.cpp)
target_link_libraries(calibrate_tool_tests PRIVATE safetrack_calibration safetrack_daemon_support
                                                   yaml-cpp GTest::gtest_main)
target_compile_definitions(calibrate_tool_tests PRIVATE
  SAFETRACK_CALIBRATE_BIN="$<TARGET_FILE:safetrack-calibrate>"
  SAFETRACK_SIM_DEPTH_CONFIG="${PROJECT_SOURCE_DIR}/config/sim-depth.yaml")
add_dependencies(calibrate_tool_tests safetrack-calibrate)
safetrack_target_defaults(calibrate_tool_tests)
gtest_discover_tests(calibrate_tool_tests PROPERTIES LABELS calibration)
