# Robot model: core/robot_model (tree, forward kinematics) and the URDF loader
# (drivers/robot_model) against config/robot/demo_manipulator.urdf. Label core.
add_executable(robot_model_tests robot_model_test.cpp urdf_loader_test.cpp)
target_link_libraries(robot_model_tests PRIVATE safetrack_robot_urdf GTest::gtest_main)
target_compile_definitions(robot_model_tests PRIVATE
  SAFETRACK_ROBOT_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config/robot")
safetrack_target_defaults(robot_model_tests)
gtest_discover_tests(robot_model_tests PROPERTIES LABELS core)
