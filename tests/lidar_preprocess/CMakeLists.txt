# Shared lidar preprocessing, the device-clock estimator and the scan plausibility monitor
# (drivers/common), label drivers.
add_executable(lidar_preprocess_tests lidar_preprocess_test.cpp device_clock_test.cpp
                                      plausibility_test.cpp)
target_link_libraries(lidar_preprocess_tests PRIVATE safetrack_driver_common
                                                     safetrack_test_alloc_counter GTest::gtest_main)
target_compile_definitions(lidar_preprocess_tests PRIVATE
  SAFETRACK_SICK_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data/sick")
safetrack_target_defaults(lidar_preprocess_tests)
gtest_discover_tests(lidar_preprocess_tests PROPERTIES LABELS drivers)
