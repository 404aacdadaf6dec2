# bench_latency: the step test in its long form (1000 steps each: idle, with a CPU hog on the
# other core, and CPU hog + SCHED_FIFO when root) against this build's safetrackd, reporting
# p50/p95/p99/p99.9/max from the last byte of the telegram to the STOP taken over DDS as
# counters [ms]. Not in ctest (it measures; tests/latency asserts). See docs/LATENCY.md.
#   CYCLONEDDS_URI=file://$PWD/config/cyclonedds-loopback.xml build/bench/latency/bench_latency
# SAFETRACK_LATENCY_BENCH_STEPS overrides the 1000 steps; SAFETRACKD another daemon.
add_executable(bench_latency latency_bench.cpp)
target_link_libraries(bench_latency PRIVATE safetrack_latency benchmark::benchmark)
target_compile_definitions(bench_latency PRIVATE SAFETRACKD_PATH="$<TARGET_FILE:safetrackd>")
add_dependencies(bench_latency safetrackd)
safetrack_target_defaults(bench_latency)
