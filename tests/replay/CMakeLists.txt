# safetrack-replay's library (tools/replay, label replay): the message decoders on real bytes of
# the leg_tracker recording (tests/data/leg_tracker), malformed messages counted and skipped, the
# daemon's cycle schedule in virtual time and a deterministic replay.
add_executable(replay_tests replay_test.cpp)
target_link_libraries(replay_tests PRIVATE safetrack_replay safetrack_rosbag_storage
                                           GTest::gtest_main)
target_compile_definitions(replay_tests PRIVATE
  SAFETRACK_LEG_TRACKER_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data/leg_tracker")
safetrack_target_defaults(replay_tests)
gtest_discover_tests(replay_tests PROPERTIES LABELS replay)
