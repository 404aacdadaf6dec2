# bench_safety_decision: SafetyDecision::decide per cycle for 10 .. 1000 predicted tracks,
# without the arm, with the arm held, and with the arm swept along the plan's joints (the demo
# manipulator). Figures and command: bench/safety/safety_decision_bench.cpp.
add_executable(bench_safety_decision safety_decision_bench.cpp)
target_link_libraries(bench_safety_decision PRIVATE safetrack_core safetrack_robot_urdf
                                                    benchmark::benchmark)
# The tests' track builder (tests/safety/safety_test_support.hpp).
target_include_directories(bench_safety_decision PRIVATE ${PROJECT_SOURCE_DIR}/tests/safety)
target_compile_definitions(bench_safety_decision PRIVATE
  SAFETRACK_DEMO_URDF="${PROJECT_SOURCE_DIR}/config/robot/demo_manipulator.urdf")
safetrack_target_defaults(bench_safety_decision)
