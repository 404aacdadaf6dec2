# The evaluation tool's library (tools/eval): CLEAR-MOT on hand-computed cases, recordings, ground
# truth, the in-process runner. Label "eval":  ctest -L eval
add_executable(eval_tests clear_mot_test.cpp evaluation_test.cpp recording_eval_test.cpp)
target_link_libraries(eval_tests PRIVATE safetrack_eval GTest::gtest_main)
safetrack_target_defaults(eval_tests)
gtest_discover_tests(eval_tests PROPERTIES LABELS eval)
