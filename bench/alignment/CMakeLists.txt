# bench_alignment: shape alignment by branch and bound versus brute force, for typical shapes
# (person, table legs, walls) and search radii. Run it from a non-sanitized build; figures and
# the command are in docs/EVALUATION.md.
add_executable(bench_alignment alignment_bench.cpp)
target_link_libraries(bench_alignment PRIVATE safetrack_core benchmark::benchmark)
safetrack_target_defaults(bench_alignment)
