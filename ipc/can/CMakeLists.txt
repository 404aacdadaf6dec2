# ipc/can: the CAN safety link (docs/CAN.md): the pure frame codec and receiver-side checker,
# the candump log parser, and the SocketCAN cyclic sender CanSafetyLink.
add_library(safetrack_ipc_can
  src/frame_codec.cpp
  src/candump_log.cpp
  src/can_socket.cpp
  src/can_safety_link.cpp
)
target_include_directories(safetrack_ipc_can PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# Header-only use of core (Expected, MonoTimeNs, param_archive) and of the DDS message header
# (SafetyCommandKind, SafetyReason, HealthState, SafetyCommandData: the CAN frame carries the very
# same enumerations). No link to safetrack_core or safetrack_ipc_dds: the CAN tools and the QEMU
# test binary stay free of Eigen and Cyclone DDS.
target_include_directories(safetrack_ipc_can PUBLIC
  ${PROJECT_SOURCE_DIR}/core/include
  ${PROJECT_SOURCE_DIR}/ipc/dds/include)
target_compile_features(safetrack_ipc_can PUBLIC cxx_std_20)
target_link_libraries(safetrack_ipc_can PUBLIC Threads::Threads)
safetrack_target_defaults(safetrack_ipc_can)
