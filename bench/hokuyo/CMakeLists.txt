# bench_hokuyo: parse + preprocess one UTM-30LX-EW scan (1081 steps); docs/drivers/hokuyo.md.
add_executable(bench_hokuyo hokuyo_bench.cpp alloc_count.cpp)
target_link_libraries(bench_hokuyo PRIVATE safetrack_driver_hokuyo_codec safetrack_driver_sim
                                           benchmark::benchmark)
safetrack_target_defaults(bench_hokuyo)
