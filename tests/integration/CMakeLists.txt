# Integration tests: the real safetrackd and safetrack-echo binaries as separate processes,
# talking over Cyclone DDS restricted to the loopback interface.
add_executable(daemon_process_tests daemon_process_test.cpp)
target_link_libraries(daemon_process_tests PRIVATE
  safetrack_test_child_process safetrack_test_fake_systemd nlohmann_json::nlohmann_json
  GTest::gtest_main)
target_compile_definitions(daemon_process_tests PRIVATE
  SAFETRACKD_PATH="$<TARGET_FILE:safetrackd>"
  SAFETRACK_ECHO_PATH="$<TARGET_FILE:safetrack-echo>"
  CYCLONEDDS_LOOPBACK_CONFIG="${PROJECT_SOURCE_DIR}/config/cyclonedds-loopback.xml")
add_dependencies(daemon_process_tests safetrackd safetrack-echo)
safetrack_target_defaults(daemon_process_tests)
gtest_discover_tests(daemon_process_tests PROPERTIES LABELS "integration;pipeline" TIMEOUT 120)
