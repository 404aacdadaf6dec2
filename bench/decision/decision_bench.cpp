// One safety decision as the daemon's fusion cycle runs it: SafetyDecision::decide with the shipped
// defaults (SafetyDecisionParams{}, PredictionParams{}: 2 s horizon at 0.1 s, at most 256 predicted
// tracks) on N objects spread over the default 16 m grid. Each object is a 0.2 m square, 4 cells of
// 0.1 m, a track of its own while the predictor has room (half of them moving at 1 m/s), and its 4
// cells are raw occupied cells for the backstop, so 1000 objects are 256 tracks and 4000 cells. The
// robot drives at 1 m/s along a straight plan. The time reported is the thread's CPU time of
// decide() (CLOCK_THREAD_CPUTIME_ID), so other work on a shared machine does not inflate it.
//
// Run (Release or RelWithDebInfo, not sanitized):
//   bench_decision --benchmark_repetitions=5
//
// Measured (RelWithDebInfo, a 2-core machine shared with other builds; medians of 5, us per
// decide(); two runs): 10 objects 10 / 12 (backstop off / on, 40 cells), 100 objects 74-75 / 85
// (400 cells), 1000 objects 194-195 / 262-358 (256 tracks, 4000 cells). The backstop adds about
// 0.02-0.04 us per cell; the cycle period is 50 ms.
#include <benchmark/benchmark.h>

#include <array>
#include <cmath>
#include <ctime>
#include <vector>

#include "safetrack/core/prediction.hpp"
#include "safetrack/core/safety_decision.hpp"

namespace {

using namespace safetrack;

double cpu_s() {
  timespec t{};
  ::clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

void BM_SafetyDecision(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const bool backstop = state.range(1) != 0;
  const PredictionParams prediction;  // shipped defaults
  const SafetyDecisionParams params;
  const GridParams grid_params;
  const GridGeometry grid = GridGeometry::of(grid_params);
  Predictor predictor(prediction, grid);
  SafetyDecision decision(params, prediction);

  const int side = static_cast<int>(std::ceil(std::sqrt(static_cast<double>(n))));
  const double spacing = 15.0 / side;
  std::vector<Eigen::Vector2d> cells;
  for (int i = 0; i < n; ++i) {
    const double x = -7.5 + (i % side + 0.5) * spacing;
    const double y = -7.5 + (i / side + 0.5) * spacing;
    const auto ix = static_cast<std::int16_t>(std::floor((x - grid.origin_m) / grid.resolution_m));
    const auto iy = static_cast<std::int16_t>(std::floor((y - grid.origin_m) / grid.resolution_m));
    const std::array<GridCell, 4> footprint{
        {{ix, iy},
         {static_cast<std::int16_t>(ix + 1), iy},
         {ix, static_cast<std::int16_t>(iy + 1)},
         {static_cast<std::int16_t>(ix + 1), static_cast<std::int16_t>(iy + 1)}}};
    for (const GridCell& c : footprint)
      cells.emplace_back(grid.center_x(c.ix), grid.center_y(c.iy));
    Track t;
    t.id = static_cast<std::uint64_t>(i + 1);
    t.state = TrackState::kConfirmed;
    t.is_moving = i % 2 == 0;
    t.x_m = x + 0.05;
    t.y_m = y + 0.05;
    t.vx_mps = t.is_moving ? std::cos(0.7 * i) : 0.0;
    t.vy_mps = t.is_moving ? std::sin(0.7 * i) : 0.0;
    t.covariance.fill(0.0);
    t.covariance[0] = t.covariance[5] = 0.05 * 0.05;
    t.covariance[10] = t.covariance[15] = 0.2 * 0.2;
    predictor.add(t, footprint);  // beyond max_tracks: counted, the cells still protect
  }
  std::vector<PlannedPose> plan;
  for (int k = 0; k <= 25; ++k) plan.push_back({0.1 * k, {0.1 * k, 0.0, 0.0}});
  SafetyInput in;
  in.tracks = predictor.tracks();
  in.plan_available = true;
  in.plan = plan;
  in.velocity = {1.0, 0.0, 0.0};
  if (backstop) in.occupied = {cells, 0.5 * std::sqrt(2.0) * grid.resolution_m};
  MonoTimeNs now = 0;
  for (auto _ : state) {
    in.stamp_ns = now += 50'000'000;
    const double t0 = cpu_s();
    benchmark::DoNotOptimize(decision.decide(in).command);
    state.SetIterationTime(cpu_s() - t0);
  }
  state.counters["objects"] = n;
  state.counters["tracks"] = static_cast<double>(predictor.tracks().size());
  state.counters["cells"] = backstop ? static_cast<double>(cells.size()) : 0.0;
}
BENCHMARK(BM_SafetyDecision)
    ->ArgNames({"objects", "backstop"})
    ->ArgsProduct({{10, 100, 1000}, {0, 1}})
    ->UseManualTime()
    ->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
