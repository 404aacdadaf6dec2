# Extrinsic calibration (drivers/calibration): temporal median, camera frames and mount form,
# the visible reference cloud, GICP convergence from 10 cm / 10 deg initial errors on the
# simulated demo robot, and each refusal. Label core.
add_executable(calibration_tests calibration_test.cpp)
target_link_libraries(calibration_tests PRIVATE safetrack_calibration safetrack_robot_urdf
                                                GTest::gtest_main)
target_compile_definitions(calibration_tests PRIVATE
  SAFETRACK_DEMO_URDF="${PROJECT_SOURCE_DIR}/config/robot/demo_manipulator.urdf")
safetrack_target_defaults(calibration_tests)
gtest_discover_tests(calibration_tests PROPERTIES LABELS core)
