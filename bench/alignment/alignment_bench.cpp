// Shape alignment (core/shape_alignment.hpp): branch and bound versus brute force on the shapes
// the tracker aligns every cycle, at several search radii. Counters: nodes = displacement boxes
// evaluated per call (brute force: (2R+1)^2), overlap = cells in common at the result.
//
//   bench_alignment --benchmark_min_time=0.2
#include <benchmark/benchmark.h>

#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "safetrack/core/shape_alignment.hpp"

namespace {

using safetrack::align_shapes;
using safetrack::align_shapes_brute_force;
using safetrack::AlignmentParams;
using safetrack::AlignmentResult;
using safetrack::AlignmentWorkspace;
using safetrack::GridCell;
using Cells = std::vector<GridCell>;

GridCell cell(int x, int y) {
  return GridCell{static_cast<std::int16_t>(x), static_cast<std::int16_t>(y)};
}

Cells shifted(const Cells& in, int dx, int dy) {
  Cells out;
  for (const GridCell& c : in) out.push_back(cell(c.ix + dx, c.iy + dy));
  return out;
}

/// A track shape and the hypothesis it should align to, as the tracker sees them.
struct Case {
  const char* name;
  Cells track;
  Cells hypothesis;
};

std::vector<Case> make_cases() {
  std::vector<Case> cases;
  // Person, 4 cells: the near arcs of two legs (2 cells each), moved one cell, the legs swapped
  // in stride (one leg a cell further ahead).
  {
    const Cells t{cell(80, 80), cell(80, 81), cell(80, 83), cell(81, 84)};
    const Cells h{cell(81, 81), cell(81, 82), cell(82, 84), cell(82, 85)};
    cases.push_back({"person_4", t, h});
  }
  // Person, 12 cells: two leg blobs of 6, moved (1, -1), one cell of each changed.
  {
    Cells t;
    for (const auto& [x, y] : {std::pair{80, 80}, std::pair{80, 83}}) {
      for (int dx = 0; dx < 3; ++dx) {
        for (int dy = 0; dy < 2; ++dy) t.push_back(cell(x + dx, y + dy));
      }
    }
    Cells h = shifted(t, 1, -1);
    h[0] = cell(h[0].ix - 1, h[0].iy);
    h[7] = cell(h[7].ix, h[7].iy + 2);
    cases.push_back({"person_12", t, h});
  }
  // Table legs: four legs of 1-2 cells at the corners of an 11 x 7 cell table; the hypothesis
  // misses one occluded leg (the centroid jumps, the shape does not).
  {
    const Cells t{cell(60, 60), cell(61, 60), cell(70, 60),
                  cell(60, 66), cell(70, 66), cell(70, 67)};
    const Cells h{cell(60, 60), cell(61, 60), cell(70, 60), cell(70, 66), cell(70, 67)};
    cases.push_back({"table_legs", t, h});
  }
  // Wall, 100 cells in a row; the hypothesis is the 80 visible ones (the rest occluded).
  {
    Cells t;
    for (int i = 0; i < 100; ++i) t.push_back(cell(30 + i, 20));
    Cells h;
    for (int i = 10; i < 90; ++i) h.push_back(cell(30 + i, 20));
    cases.push_back({"wall_100", t, h});
  }
  // Wall, 100 cells along a diagonal, two cells thick in places (a lidar's noisy line).
  {
    std::mt19937 rng(4);
    Cells t;
    for (int i = 0; i < 70; ++i) {
      t.push_back(cell(40 + i, 40 + i));
      if (rng() % 3 == 0) t.push_back(cell(41 + i, 40 + i));
    }
    t.resize(std::min<std::size_t>(t.size(), 100));
    Cells h = shifted(t, 0, 1);
    h.resize(h.size() * 3 / 4);
    cases.push_back({"wall_diag_100", t, h});
  }
  return cases;
}

const std::vector<Case>& cases() {
  static const std::vector<Case> c = make_cases();
  return c;
}

template <bool kBranchAndBound>
void BM_Align(benchmark::State& state) {
  const Case& c = cases()[static_cast<std::size_t>(state.range(0))];
  AlignmentParams params;
  params.search_radius_cells = static_cast<int>(state.range(1));
  AlignmentWorkspace ws(params);
  AlignmentResult r;
  for (auto _ : state) {
    r = kBranchAndBound ? align_shapes(c.track, c.hypothesis, params, ws)
                        : align_shapes_brute_force(c.track, c.hypothesis, params, ws);
    benchmark::DoNotOptimize(r);
  }
  state.SetLabel(std::string(c.name) + " R=" + std::to_string(params.search_radius_cells) + " d=(" +
                 std::to_string(r.dx_cells) + "," + std::to_string(r.dy_cells) + ")");
  state.counters["nodes"] = r.nodes_expanded;
  state.counters["overlap"] = r.overlap_cells;
}

void arguments(benchmark::internal::Benchmark* b) {
  for (int shape = 0; shape < 5; ++shape) {
    for (const int radius : {3, 5, 8, 12}) b->Args({shape, radius});
  }
}

BENCHMARK(BM_Align<true>)->Name("BranchAndBound")->Apply(arguments);
BENCHMARK(BM_Align<false>)->Name("BruteForce")->Apply(arguments);

}  // namespace

BENCHMARK_MAIN();
