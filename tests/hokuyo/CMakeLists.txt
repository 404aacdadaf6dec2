# Tests of drivers/hokuyo and tools/hokuyo-emulator (LABEL hokuyo). Every wait is bounded.

# The pure codec: no sockets, no threads.
add_executable(hokuyo_codec_tests
  scip_test.cpp
  scip_reply_test.cpp
  reply_framer_test.cpp
  scan_conversion_test.cpp
  scan_clock_test.cpp
)
target_link_libraries(hokuyo_codec_tests PRIVATE safetrack_driver_hokuyo_codec GTest::gtest_main)
target_compile_definitions(hokuyo_codec_tests PRIVATE
  SAFETRACK_HOKUYO_TEST_DATA="${PROJECT_SOURCE_DIR}/tests/data/hokuyo")
safetrack_target_defaults(hokuyo_codec_tests)
gtest_discover_tests(hokuyo_codec_tests PROPERTIES LABELS hokuyo TIMEOUT 60)

# The driver against the in-process emulator through real sockets on 127.0.0.1.
add_executable(hokuyo_driver_tests hokuyo_driver_test.cpp)
target_link_libraries(hokuyo_driver_tests PRIVATE safetrack_driver_hokuyo safetrack_hokuyo_emulator
                                                  safetrack_test_alloc_counter GTest::gtest_main)
safetrack_target_defaults(hokuyo_driver_tests)
gtest_discover_tests(hokuyo_driver_tests PROPERTIES LABELS hokuyo TIMEOUT 60)

# The emulator program as a child process (port on stdout, SIGTERM, --duration-s).
add_executable(hokuyo_emulator_process_tests hokuyo_emulator_process_test.cpp)
target_link_libraries(hokuyo_emulator_process_tests PRIVATE safetrack_test_child_process
                                                            GTest::gtest_main)
target_compile_definitions(hokuyo_emulator_process_tests PRIVATE
  HOKUYO_EMULATOR_PATH="$<TARGET_FILE:safetrack-hokuyo-emulator>")
add_dependencies(hokuyo_emulator_process_tests safetrack-hokuyo-emulator)
safetrack_target_defaults(hokuyo_emulator_process_tests)
gtest_discover_tests(hokuyo_emulator_process_tests PROPERTIES LABELS hokuyo TIMEOUT 60)

# tests/fuzz has no CMakeLists.txt of its own (yet): add the Hokuyo fuzz folder from here,
# unless a tests/fuzz/CMakeLists.txt (sorted before tests/hokuyo) already did.
if(NOT TARGET hokuyo_fuzz_replay)
  add_subdirectory(${PROJECT_SOURCE_DIR}/tests/fuzz/hokuyo ${CMAKE_BINARY_DIR}/tests/fuzz/hokuyo)
endif()
