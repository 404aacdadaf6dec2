# Fuzzing the SICK codec (fuzz_sick_parser.cpp).
#  * Always (tests on): fuzz_sick_parser_regression replays corpus/ and regressions/ as a ctest
#    (label sick), so every former crash stays fixed in the gcc and sanitizer builds.
#  * With clang and -DSAFETRACK_BUILD_FUZZ=ON: the libFuzzer binary fuzz_sick_parser
#    (see docs/drivers/sick.md for the bounded run command).

add_executable(fuzz_sick_parser_regression fuzz_sick_parser.cpp
               ${PROJECT_SOURCE_DIR}/tests/fuzz/common/fuzz_replay_main.cpp)
target_link_libraries(fuzz_sick_parser_regression PRIVATE safetrack_driver_sick)
safetrack_target_defaults(fuzz_sick_parser_regression)
add_test(NAME fuzz_sick_parser_regression
         COMMAND fuzz_sick_parser_regression ${CMAKE_CURRENT_SOURCE_DIR}/corpus
                 ${CMAKE_CURRENT_SOURCE_DIR}/regressions)
set_tests_properties(fuzz_sick_parser_regression PROPERTIES LABELS sick TIMEOUT 120)

if(SAFETRACK_BUILD_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "SAFETRACK_BUILD_FUZZ needs clang (CC=clang CXX=clang++)")
  endif()
  # The codec sources are compiled into the fuzzer itself so libFuzzer's coverage
  # instrumentation sees them (a prebuilt library would be fuzzed blind).
  add_executable(fuzz_sick_parser fuzz_sick_parser.cpp
    ${PROJECT_SOURCE_DIR}/drivers/sick/src/cola.cpp
    ${PROJECT_SOURCE_DIR}/drivers/sick/src/scan_data.cpp
    ${PROJECT_SOURCE_DIR}/drivers/sick/src/scan_convert.cpp
    ${PROJECT_SOURCE_DIR}/drivers/common/src/lidar_preprocess.cpp
    ${PROJECT_SOURCE_DIR}/drivers/common/src/plausibility.cpp)
  target_include_directories(fuzz_sick_parser PRIVATE
    ${PROJECT_SOURCE_DIR}/drivers/sick/include ${PROJECT_SOURCE_DIR}/drivers/common/include
    ${PROJECT_SOURCE_DIR}/core/include)
  target_compile_options(fuzz_sick_parser PRIVATE -fsanitize=fuzzer,address,undefined
                                                  -fno-sanitize-recover=undefined)
  target_link_options(fuzz_sick_parser PRIVATE -fsanitize=fuzzer,address,undefined)
  safetrack_target_defaults(fuzz_sick_parser)
endif()
