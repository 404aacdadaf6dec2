add_executable(sim_tests sim_world_test.cpp scenarios_test.cpp)
target_link_libraries(sim_tests PRIVATE safetrack_driver_sim GTest::gtest_main)
safetrack_target_defaults(sim_tests)
gtest_discover_tests(sim_tests PROPERTIES LABELS sim)
