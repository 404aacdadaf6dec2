# CAN safety link tests (ctest -L can). Host tests run on this kernel, which has no CAN: codec,
# checker, candump parsing, the named EAFNOSUPPORT error, and the sender thread on an AF_UNIX
# socket pair. The real-kernel test boots Debian's kernel under QEMU (ctest -L qemu).
add_executable(can_test
  frame_codec_test.cpp
  candump_log_test.cpp
  can_link_test.cpp
)
target_link_libraries(can_test PRIVATE safetrack_ipc_can GTest::gtest_main Threads::Threads)
safetrack_target_defaults(can_test)
gtest_discover_tests(can_test
  TEST_PREFIX "can."
  PROPERTIES LABELS can TIMEOUT 60
  DISCOVERY_TIMEOUT 30)

add_executable(can_decode_tool_test can_decode_tool_test.cpp)
target_link_libraries(can_decode_tool_test PRIVATE safetrack_ipc_can safetrack_test_child_process
                                                   GTest::gtest_main)
target_compile_definitions(can_decode_tool_test PRIVATE
  SAFETRACK_CAN_DECODE_PATH="$<TARGET_FILE:safetrack-can-decode>")
add_dependencies(can_decode_tool_test safetrack-can-decode)
safetrack_target_defaults(can_decode_tool_test)
gtest_discover_tests(can_decode_tool_test
  TEST_PREFIX "can."
  PROPERTIES LABELS can TIMEOUT 60
  DISCOVERY_TIMEOUT 30)

# Runs inside the QEMU guest: the project's CAN library on a real kernel with vcan.
add_executable(can_vm_sender can_vm_sender.cpp)
target_link_libraries(can_vm_sender PRIVATE safetrack_ipc_can)
safetrack_target_defaults(can_vm_sender)

# The real-kernel test: assembles kernel + initramfs (debs fetched with apt-get download and
# cached in the build dir), boots it, checks the candump log with safetrack-can-decode.
# Exit code 77 (skip) only when qemu-system-x86_64 cannot run at all.
add_test(NAME can_qemu_real_kernel
  COMMAND ${PROJECT_SOURCE_DIR}/scripts/qemu-can/run-can-test.sh
          --cache-dir ${CMAKE_BINARY_DIR}/qemu-can-cache
          --work-dir ${CMAKE_CURRENT_BINARY_DIR}/qemu-can-work
          --sender $<TARGET_FILE:can_vm_sender>
          --decoder $<TARGET_FILE:safetrack-can-decode>)
set_tests_properties(can_qemu_real_kernel PROPERTIES
  LABELS "can;qemu"
  SKIP_RETURN_CODE 77
  TIMEOUT 900
  RUN_SERIAL TRUE)
