add_executable(core_tests
  fusion_grid_test.cpp
  clustering_test.cpp
  pose_history_test.cpp
)
target_link_libraries(core_tests PRIVATE safetrack_core GTest::gtest_main)
safetrack_target_defaults(core_tests)
gtest_discover_tests(core_tests PROPERTIES LABELS core)

# The whole cycle against the simulator's ground truth, with the counting allocator.
add_executable(fusion_cycle_tests fusion_cycle_test.cpp)
target_link_libraries(fusion_cycle_tests PRIVATE safetrack_core safetrack_driver_sim
                                                 safetrack_test_alloc_counter GTest::gtest_main)
safetrack_target_defaults(fusion_cycle_tests)
# One label word: gtest_discover_tests drops all but the first entry of a LABELS list, and
# ctest -L is a regex, so 'core_pipeline' is selected by both -L core and -L pipeline.
gtest_discover_tests(fusion_cycle_tests PROPERTIES LABELS core_pipeline)
