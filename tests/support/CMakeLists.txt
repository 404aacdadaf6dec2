# Test support: a global operator new that counts, so a test can assert a code path allocates
# nothing. Link it only into test binaries that want it: it replaces operator new process-wide.
add_library(safetrack_test_alloc_counter STATIC alloc_counter.cpp)
target_include_directories(safetrack_test_alloc_counter PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
safetrack_target_defaults(safetrack_test_alloc_counter)

# Real child processes with bounded waits, for integration tests.
add_library(safetrack_test_child_process STATIC child_process.cpp)
target_include_directories(safetrack_test_child_process PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
safetrack_target_defaults(safetrack_test_child_process)
