# bench_decision: one SafetyDecision::decide with the shipped defaults (prediction horizon 2 s,
# 256 tracks, 16 m grid at 0.1 m) for 10 .. 1000 objects and their raw occupied cells, the robot
# at 1 m/s on a plan (command and figures: bench/decision/decision_bench.cpp).
add_executable(bench_decision decision_bench.cpp)
target_link_libraries(bench_decision PRIVATE safetrack_core benchmark::benchmark)
safetrack_target_defaults(bench_decision)
