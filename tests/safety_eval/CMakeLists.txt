# The safety scenarios (tools/safety-eval) through the whole pipeline in process: prediction
# reacts no later than the stationary comparison, no stop when nobody comes near, a slow-down
# before the separation falls below S_p. Label "eval":  ctest -L eval
add_executable(safety_eval_tests safety_eval_test.cpp)
target_link_libraries(safety_eval_tests PRIVATE safetrack_safety_eval GTest::gtest_main)
safetrack_target_defaults(safety_eval_tests)
gtest_discover_tests(safety_eval_tests PROPERTIES LABELS eval)
