# safetrack-can-decode: decodes and checks safetrack CAN safety frames from a candump -L log or a
# live SocketCAN interface (docs/CAN.md). Exit code 1 on any protocol, timing or bus error.
add_executable(safetrack-can-decode main.cpp analyzer.cpp)
target_link_libraries(safetrack-can-decode PRIVATE safetrack_ipc_can CLI11::CLI11)
safetrack_target_defaults(safetrack-can-decode)
install(TARGETS safetrack-can-decode RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
