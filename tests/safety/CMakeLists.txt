# Prediction and safety decision (core/), with the counting allocator for the hot-path rule.
add_executable(safety_tests prediction_test.cpp safety_decision_test.cpp safety_policy_test.cpp)
target_link_libraries(safety_tests PRIVATE safetrack_core safetrack_test_alloc_counter
                                           GTest::gtest_main)
safetrack_target_defaults(safety_tests)
gtest_discover_tests(safety_tests PROPERTIES LABELS core)
