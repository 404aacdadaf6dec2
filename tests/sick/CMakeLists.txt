# SICK driver tests (label sick): the pure codec on the real TiM capture (tests/data/sick), and
# the driver against the emulator through real sockets on 127.0.0.1.
add_executable(sick_codec_tests cola_test.cpp scan_data_test.cpp framer_test.cpp)
target_link_libraries(sick_codec_tests PRIVATE safetrack_driver_sick GTest::gtest_main)
target_compile_definitions(sick_codec_tests PRIVATE
  SAFETRACK_SICK_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data/sick")
safetrack_target_defaults(sick_codec_tests)
gtest_discover_tests(sick_codec_tests PROPERTIES LABELS sick)

add_executable(sick_driver_tests sick_driver_test.cpp)
target_link_libraries(sick_driver_tests PRIVATE safetrack_driver_sick safetrack_sick_emulator
                                                safetrack_test_alloc_counter GTest::gtest_main)
safetrack_target_defaults(sick_driver_tests)
gtest_discover_tests(sick_driver_tests PROPERTIES LABELS sick TIMEOUT 60)

add_executable(sick_emulator_process_tests emulator_process_test.cpp)
target_link_libraries(sick_emulator_process_tests PRIVATE safetrack_driver_sick
                      safetrack_test_child_process GTest::gtest_main)
target_compile_definitions(sick_emulator_process_tests PRIVATE
  SAFETRACK_SICK_EMULATOR_PATH="$<TARGET_FILE:safetrack-sick-emulator>")
add_dependencies(sick_emulator_process_tests safetrack-sick-emulator)
safetrack_target_defaults(sick_emulator_process_tests)
gtest_discover_tests(sick_emulator_process_tests PROPERTIES LABELS sick TIMEOUT 60)

# SickParams through the daemon's YAML archives, as the daemon config will load it.
add_executable(sick_params_tests sick_params_test.cpp)
target_link_libraries(sick_params_tests PRIVATE safetrack_driver_sick safetrack_daemon_support
                                                GTest::gtest_main)
safetrack_target_defaults(sick_params_tests)
gtest_discover_tests(sick_params_tests PROPERTIES LABELS sick)

# The fuzz target's folder has no parent CMakeLists.txt of its own yet: add it from here.
if(NOT EXISTS ${PROJECT_SOURCE_DIR}/tests/fuzz/CMakeLists.txt)
  add_subdirectory(${PROJECT_SOURCE_DIR}/tests/fuzz/sick ${CMAKE_CURRENT_BINARY_DIR}/fuzz)
endif()
