safetrack_add_all_subdirectories()

# The room's one target: everything that moves data between threads and processes.
add_library(safetrack_ipc INTERFACE)
target_link_libraries(safetrack_ipc INTERFACE safetrack_ipc_shm safetrack_ipc_dds safetrack_ipc_can)
