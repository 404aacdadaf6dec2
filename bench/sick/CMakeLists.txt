# bench_sick: parse + convert + preprocess of one LMS5xx scan (1141 beams), CoLa-B and CoLa-A.
# Run (not sanitized): bench_sick --benchmark_repetitions=5 (see docs/drivers/sick.md).
add_executable(bench_sick sick_bench.cpp alloc_count.cpp)
target_link_libraries(bench_sick PRIVATE safetrack_driver_sick benchmark::benchmark)
safetrack_target_defaults(bench_sick)
