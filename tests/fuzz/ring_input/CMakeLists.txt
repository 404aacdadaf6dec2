# What safetrackd accepts from its rings (daemon/safetrackd batch_check.cpp, snapshot.cpp): a
# sensor batch and a fusion snapshot are untrusted bytes (issue 15), fuzz_ring_input.cpp. The two
# sources are compiled into the target: the daemon library around them is not needed.
safetrack_add_fuzz_target(fuzz_ring_input
  SOURCES fuzz_ring_input.cpp ${PROJECT_SOURCE_DIR}/daemon/safetrackd/batch_check.cpp
          ${PROJECT_SOURCE_DIR}/daemon/safetrackd/snapshot.cpp
  INCLUDES ${PROJECT_SOURCE_DIR}/daemon/safetrackd
  LIBS safetrack_core safetrack_ipc_dds
  REPLAY corpus crashes
  LABELS ring)
