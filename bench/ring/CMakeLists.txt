# bench_ring: ShmRing versus boost::lockfree::spsc_queue (header-only), throughput and round-trip
# latency. Run it from a non-sanitized build: see ipc/README.md for the command and figures.
find_package(Boost 1.74 REQUIRED CONFIG)
add_executable(bench_ring ring_bench.cpp)
target_link_libraries(bench_ring PRIVATE safetrack_ipc_shm Boost::headers benchmark::benchmark
                                         Threads::Threads)
safetrack_target_defaults(bench_ring)
