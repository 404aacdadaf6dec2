# Fuzzing of the SCIP 2.0 framer and parsers (docs/drivers/hokuyo.md, "Fuzzing").
#
# hokuyo_fuzz_replay (any compiler, always built with the tests): replays corpus/ and crashes/
#   through the fuzz target in the normal test run (LABEL hokuyo).
# fuzz_scip_parser (clang + libFuzzer, -DSAFETRACK_BUILD_FUZZ=ON): the fuzzer itself, with
#   ASan and UBSan. The codec sources are compiled into it so that they carry the coverage
#   instrumentation; nothing else in the tree is affected.

set(hokuyo_codec_dir ${PROJECT_SOURCE_DIR}/drivers/hokuyo)

add_executable(hokuyo_fuzz_replay fuzz_scip_parser.cpp
               ${PROJECT_SOURCE_DIR}/tests/fuzz/common/fuzz_replay_main.cpp)
target_link_libraries(hokuyo_fuzz_replay PRIVATE safetrack_driver_hokuyo_codec)
safetrack_target_defaults(hokuyo_fuzz_replay)
add_test(NAME hokuyo_fuzz_regression
         COMMAND hokuyo_fuzz_replay ${CMAKE_CURRENT_SOURCE_DIR}/corpus
                 ${CMAKE_CURRENT_SOURCE_DIR}/crashes)
set_tests_properties(hokuyo_fuzz_regression PROPERTIES LABELS "hokuyo;fuzz" TIMEOUT 120)

if(SAFETRACK_BUILD_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "SAFETRACK_BUILD_FUZZ needs clang (libFuzzer): configure with "
                        "-DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang")
  endif()
  add_executable(fuzz_scip_parser
    fuzz_scip_parser.cpp
    ${hokuyo_codec_dir}/src/scip.cpp
    ${hokuyo_codec_dir}/src/reply_framer.cpp
    ${hokuyo_codec_dir}/src/scip_reply.cpp
    ${hokuyo_codec_dir}/src/scip_writer.cpp
    ${hokuyo_codec_dir}/src/scan_conversion.cpp
  )
  target_include_directories(fuzz_scip_parser PRIVATE
    ${hokuyo_codec_dir}/include
    ${PROJECT_SOURCE_DIR}/drivers/common/include
    ${PROJECT_SOURCE_DIR}/core/include)
  set(fuzz_flags -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined
                 -fno-omit-frame-pointer)
  target_compile_options(fuzz_scip_parser PRIVATE ${fuzz_flags})
  target_link_options(fuzz_scip_parser PRIVATE ${fuzz_flags})
  safetrack_target_defaults(fuzz_scip_parser)
endif()
