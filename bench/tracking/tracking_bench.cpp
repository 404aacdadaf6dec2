// One fusion cycle as the daemon runs it (FusionCycle::add_batch + finish: ego-motion of the held
// batches, grid, clustering, hypotheses, association, Kalman filter, shape alignment, management;
// then Predictor::predict over the default 2 s horizon) for 10, 100, 1000 and 3000 small moving
// objects spread over the default 16 m grid (0.1 m cells), with the shipped defaults throughout
// (FusionParams{} is what the config's defaults are made of: capacities, aggregate_scans, every
// step of the method). Each object is a 0.15 m square of points circling its own lattice point
// (radius 0.2 x the lattice spacing, at most 0.3 m; two turns per 64 frames), so objects move,
// touch now and then, and tracks, composite and split hypotheses all occur. The robot moves too
// (it sways forward and back by 0.3 m and turns by +-0.3 rad over the 64 frames), so the
// odometry motion is never identity: every cycle runs the ego-motion path (held batches moved
// into the current frame, track states compensated). Every object is tracked before the timed
// cycles start.
//
// The time reported is the fusion thread's CPU time for the cycle (CLOCK_THREAD_CPUTIME_ID), so
// that other work on a shared machine does not inflate it. Counters give, over the timed cycles,
// the wall-clock time per cycle (wall_p50_ms, wall_p99_ms, wall_max_ms: what the fusion thread's
// deadline sees, preemption included) and the CPU time per cycle (cpu_p50_ms, cpu_p99_ms,
// cpu_max_ms).
//
// Goal: 1000 objects within 5 ms per cycle. After the runs the program prints the median time per
// cycle, its spread over the repetitions, and the growth exponent b of t = a N^b fitted to the
// medians (least squares in log-log).
//
// Run (Release or RelWithDebInfo, not sanitized):
//   bench_tracking --benchmark_repetitions=10
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <map>
#include <numbers>
#include <utility>
#include <vector>

#include "safetrack/core/fusion_cycle.hpp"
#include "safetrack/core/pose2d.hpp"
#include "safetrack/core/prediction.hpp"

namespace {

using namespace safetrack;

constexpr int kFrames = 64;
constexpr MonoTimeNs kCycleNs = 50'000'000;

/// The robot's odometry pose at frame f: periodic over kFrames, never still between frames.
Pose2D robot_pose(int f) {
  const double phase = 2.0 * std::numbers::pi * f / kFrames;
  return {0.3 * std::sin(phase), 0.0, 0.3 * std::sin(phase + 0.5)};
}

/// Point batches of kFrames frames for `n` objects, in the robot frame of each frame.
std::vector<std::vector<ObstaclePoint>> make_frames(int n) {
  const int side = static_cast<int>(std::ceil(std::sqrt(static_cast<double>(n))));
  const double spacing = 15.0 / side;
  const double radius = std::min(0.15 * spacing, 0.3);
  const double half = std::min(0.075, 0.1 * spacing);
  const double omega = 2.0 * std::numbers::pi * 2.0 / (kFrames * 1e-9 * kCycleNs);
  std::vector<std::vector<ObstaclePoint>> frames(kFrames);
  for (int f = 0; f < kFrames; ++f) {
    const double t = f * 1e-9 * kCycleNs;
    for (int i = 0; i < n; ++i) {
      const double cx = -7.5 + (i % side + 0.5) * spacing;
      const double cy = -7.5 + (i / side + 0.5) * spacing;
      const double phase = 0.37 * i;
      const double x = cx + radius * std::cos(omega * t + phase);
      const double y = cy + radius * std::sin(omega * t + phase);
      const Pose2D to_robot = inverse(robot_pose(f));
      for (const double dx : {-half, 0.0, half}) {
        for (const double dy : {-half, 0.0, half}) {
          const Pose2D p = compose(to_robot, Pose2D{x + dx, y + dy, 0.0});
          frames[static_cast<std::size_t>(f)].push_back(
              {static_cast<float>(p.x_m), static_cast<float>(p.y_m), 0.5F});
        }
      }
    }
  }
  return frames;
}

/// The q-quantile (nearest rank) of the samples; 0 for none.
double quantile(std::vector<double> samples, double q) {
  if (samples.empty()) return 0.0;
  std::sort(samples.begin(), samples.end());
  const auto rank = static_cast<std::size_t>(std::ceil(q * static_cast<double>(samples.size())));
  return samples[std::min(samples.size() - 1, rank == 0 ? 0 : rank - 1)];
}

void BM_TrackingCycle(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const bool one_track_per_object = state.range(1) != 0;
  const auto frames = make_frames(n);
  // The shipped defaults throughout (the 16 m grid at 0.1 m, every step of the method on, the
  // capacities sized for 1000 objects): at 3000 objects they overflow, which the counters show.
  FusionParams fusion;
  TrackerParams& params = fusion.tracking;
  if (one_track_per_object) {
    // Objects closer than a person's feet are joined by the fragment, birth-grouping and
    // duplicate steps (as two feet would be); without them every object keeps a track of its own.
    params.fragment_gap_m = 0.0;
    params.birth_group_radius_m = 0.0;
    params.duplicate_merge_cycles = 0;
  }
  const std::size_t max_points = frames.front().size() + 64;
  FusionCycle cycle(fusion, std::span<const std::size_t>(&max_points, 1));
  const PredictionParams prediction_params;
  Predictor predictor(prediction_params, GridGeometry::of(fusion.grid));
  const Tracker& tracker = cycle.tracker();
  MonoTimeNs now = kCycleNs;
  std::size_t frame = 0;
  double wall_s = 0.0;
  double predict_s = 0.0;
  std::vector<double> wall_ms;
  std::vector<double> cpu_ms;
  wall_ms.reserve(1 << 16);
  cpu_ms.reserve(1 << 16);
  auto step = [&] {
    now += kCycleNs;
    BatchHeader header;
    header.sequence = static_cast<std::uint64_t>(now / kCycleNs);
    header.stamp_ns = now;
    header.point_count = static_cast<std::uint32_t>(frames[frame].size());
    timespec c0{};
    timespec c1{};
    const auto w0 = std::chrono::steady_clock::now();
    ::clock_gettime(CLOCK_THREAD_CPUTIME_ID, &c0);
    cycle.begin();
    cycle.add_batch(header, frames[frame]);
    const int f = static_cast<int>(frame);
    cycle.finish(now, relative_motion(robot_pose((f + kFrames - 1) % kFrames), robot_pose(f)));
    timespec cp{};
    ::clock_gettime(CLOCK_THREAD_CPUTIME_ID, &cp);
    predictor.predict(cycle);
    ::clock_gettime(CLOCK_THREAD_CPUTIME_ID, &c1);
    predict_s += static_cast<double>(c1.tv_sec - cp.tv_sec) +
                 1e-9 * static_cast<double>(c1.tv_nsec - cp.tv_nsec);
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
    wall_s += wall;
    frame = (frame + 1) % frames.size();
    const double cpu = static_cast<double>(c1.tv_sec - c0.tv_sec) +
                       1e-9 * static_cast<double>(c1.tv_nsec - c0.tv_nsec);
    if (wall_ms.size() < wall_ms.capacity()) {
      wall_ms.push_back(1e3 * wall);
      cpu_ms.push_back(1e3 * cpu);
    }
    return cpu;
  };
  for (int k = 0; k < kFrames; ++k) step();  // warm-up: all objects tracked
  const TrackerCounters before = tracker.counters();
  const std::uint64_t clusters_dropped_before = cycle.clustering().counters().overflow;
  wall_s = 0.0;
  predict_s = 0.0;
  wall_ms.clear();
  cpu_ms.clear();
  std::int64_t cycles = 0;
  for (auto _ : state) {
    state.SetIterationTime(step());
    ++cycles;
  }
  const TrackerCounters& after = tracker.counters();
  const auto per_cycle = [&](std::uint64_t a, std::uint64_t b) {
    return cycles > 0 ? static_cast<double>(a - b) / static_cast<double>(cycles) : 0.0;
  };
  state.counters["objects"] = n;
  state.counters["per_object"] = one_track_per_object ? 1 : 0;
  state.counters["predict_ms"] = cycles > 0 ? 1e3 * predict_s / static_cast<double>(cycles) : 0.0;
  state.counters["wall_ms"] = cycles > 0 ? 1e3 * wall_s / static_cast<double>(cycles) : 0.0;
  state.counters["wall_p50_ms"] = quantile(wall_ms, 0.50);
  state.counters["wall_p99_ms"] = quantile(wall_ms, 0.99);
  state.counters["wall_max_ms"] = quantile(wall_ms, 1.0);
  state.counters["cpu_p50_ms"] = quantile(cpu_ms, 0.50);
  state.counters["cpu_p99_ms"] = quantile(cpu_ms, 0.99);
  state.counters["cpu_max_ms"] = quantile(cpu_ms, 1.0);
  state.counters["clusters"] = static_cast<double>(cycle.clustering().clusters().size());
  state.counters["predicted"] = static_cast<double>(predictor.tracks().size());
  state.counters["tracks"] = static_cast<double>(tracker.tracks().size());
  state.counters["composites"] = per_cycle(after.composites, before.composites);
  state.counters["splits"] = per_cycle(after.split_parts, before.split_parts);
  state.counters["created"] = per_cycle(after.created, before.created);
  state.counters["track_overflow"] = per_cycle(after.overflow, before.overflow);
  state.counters["hyp_overflow"] = per_cycle(after.hypothesis_overflow, before.hypothesis_overflow);
  state.counters["overlap_overflow"] = per_cycle(after.overlap_overflow, before.overlap_overflow);
  state.counters["cand_overflow"] = per_cycle(after.candidate_overflow, before.candidate_overflow);
  state.counters["cluster_overflow"] =
      per_cycle(cycle.clustering().counters().overflow, clusters_dropped_before);
  state.counters["pred_overflow"] = static_cast<double>(predictor.counters().track_overflow);
}
BENCHMARK(BM_TrackingCycle)
    ->ArgNames({"objects", "per_object"})
    ->ArgsProduct({{10, 100, 1000, 3000}, {0, 1}})
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond);

/// Console output as usual, and the time of every run kept by object count.
class CollectingReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& r : runs) {
      const auto it = r.counters.find("objects");
      const auto variant = r.counters.find("per_object");
      if (it == r.counters.end() || variant == r.counters.end()) continue;
      const Key n{static_cast<int>(variant->second.value), static_cast<int>(it->second.value)};
      const double ms = r.GetAdjustedRealTime();  // in the benchmark's unit: ms
      if (r.run_type == Run::RT_Iteration) {
        samples_[n].push_back(ms);
      } else if (r.aggregate_name == "median") {
        median_[n] = ms;
      }
    }
    ConsoleReporter::ReportRuns(runs);
  }

  void summary() const {
    for (const int variant : {0, 1}) summary(variant);
  }

  void summary(int variant) const {
    std::printf("\n%s\nobjects  median ms/cycle  min .. max over repetitions\n",
                variant == 0 ? "defaults (fragment, birth-grouping and duplicate steps on)"
                             : "one track per object (those steps off)");
    double sx = 0.0, sy = 0.0, sxx = 0.0, sxy = 0.0;
    int k = 0;
    std::vector<std::pair<int, double>> rows;
    for (const auto& [key, ms] : median_) {
      if (key.first != variant) continue;
      const int n = key.second;
      rows.emplace_back(n, ms);
      const auto it = samples_.find(key);
      if (it != samples_.end() && !it->second.empty()) {
        const auto& s = it->second;
        std::printf("%7d  %15.3f  %.3f .. %.3f (%zu)\n", n, ms,
                    *std::min_element(s.begin(), s.end()), *std::max_element(s.begin(), s.end()),
                    s.size());
      } else {
        std::printf("%7d  %15.3f  (repetitions not reported)\n", n, ms);
      }
      const double x = std::log(static_cast<double>(n));
      const double y = std::log(ms);
      sx += x;
      sy += y;
      sxx += x * x;
      sxy += x * y;
      ++k;
    }
    if (k >= 2) {
      const double b = (k * sxy - sx * sy) / (k * sxx - sx * sx);
      std::printf("fitted growth exponent b (t ~ N^b, medians, all sizes): %.2f\n", b);
      const auto [n1, t1] = rows[rows.size() - 2];
      const auto [n2, t2] = rows[rows.size() - 1];
      std::printf("exponent between N = %d and %d: %.2f\n", n1, n2,
                  std::log(t2 / t1) / std::log(static_cast<double>(n2) / n1));
    }
  }

 private:
  using Key = std::pair<int, int>;  ///< (variant, objects)
  std::map<Key, std::vector<double>> samples_;
  std::map<Key, double> median_;
};

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  CollectingReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  reporter.summary();
  benchmark::Shutdown();
  return 0;
}
