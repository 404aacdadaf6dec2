# Prediction and safety decision (core/), with the counting allocator for the hot-path rule.
add_executable(safety_tests prediction_test.cpp safety_decision_test.cpp fail_closed_test.cpp
                            safety_policy_test.cpp)
target_link_libraries(safety_tests PRIVATE safetrack_core safetrack_test_alloc_counter
                                           GTest::gtest_main)
safetrack_target_defaults(safety_tests)
gtest_discover_tests(safety_tests PROPERTIES LABELS core)

# The arm in the decision: swept along the plan's joints, its speed in v_r (item 6 of issue 11).
add_executable(arm_sweep_tests arm_sweep_test.cpp)
target_link_libraries(arm_sweep_tests PRIVATE safetrack_core safetrack_test_alloc_counter
                                              GTest::gtest_main)
safetrack_target_defaults(arm_sweep_tests)
gtest_discover_tests(arm_sweep_tests PROPERTIES LABELS core)
