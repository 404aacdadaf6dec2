# bench_tracking: one whole fusion cycle (FusionCycle + Predictor) for 10 .. 3000 moving objects on the
# default 16 m grid; prints the time per cycle and the fitted growth exponent. Run it from a
# Release/RelWithDebInfo build (command and figures: bench/tracking/tracking_bench.cpp).
add_executable(bench_tracking tracking_bench.cpp)
target_link_libraries(bench_tracking PRIVATE safetrack_core benchmark::benchmark)
safetrack_target_defaults(bench_tracking)
