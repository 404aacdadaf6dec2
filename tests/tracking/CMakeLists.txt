# The tracker of the full method (core/: kalman_cv, hypotheses, association, tracker).
# nanoflann (header-only) is the second reference, besides brute force, for the k-d tree.
pkg_check_modules(NANOFLANN REQUIRED IMPORTED_TARGET nanoflann)

add_executable(tracking_tests
  kalman_cv_test.cpp
  hypotheses_test.cpp
  association_test.cpp
  tracker_test.cpp
  scene_model_test.cpp
)
target_link_libraries(tracking_tests PRIVATE safetrack_core PkgConfig::NANOFLANN GTest::gtest_main)
safetrack_target_defaults(tracking_tests)
gtest_discover_tests(tracking_tests PROPERTIES LABELS core)

# On the simulated robot, with the counting allocator (it replaces operator new process-wide).
add_executable(tracking_sim_tests tracker_sim_test.cpp)
target_link_libraries(tracking_sim_tests PRIVATE safetrack_core safetrack_driver_sim
                                                 safetrack_test_alloc_counter GTest::gtest_main)
safetrack_target_defaults(tracking_sim_tests)
gtest_discover_tests(tracking_sim_tests PROPERTIES LABELS core)
