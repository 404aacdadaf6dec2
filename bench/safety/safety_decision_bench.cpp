// One SafetyDecision::decide() as the fusion thread calls it, for 10, 100 and 1000 predicted
// tracks (people of 3 x 3 cells on rings 1.5 .. 7 m around the robot, walking toward it at
// 1 m/s, so that few of them can be skipped by the centre bound), the default 2 s horizon in
// 0.1 s steps, and the robot driving at 0.3 m/s along a 3 s plan. Three arm cases, with the demo
// manipulator (config/robot/demo_manipulator.urdf: 6-axis arm, gripper, two pan/tilt camera
// mounts, 13 discs):
//   arm=0  no arm: the footprint alone;
//   arm=1  the arm held at its measured pose (a plan without joints), speed from two samples;
//   arm=2  the arm swept along the plan's joint trajectory (all six arm joints moving): discs
//          per step, the planned speed up to T_r, and the measured speed.
// The Predictor runs outside the timed region; its tracks are the same for every case.
//
// Run (Release or RelWithDebInfo, not sanitized):
//   bench_safety_decision --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
//
// Figures (RelWithDebInfo, 2-core VM shared with other builds, load ~9: CPU time per decide(),
// median of 5; wall time was 2-3x that under the load):
//   tracks   no arm   arm held   arm swept
//       10    20 us      47 us       95 us
//      100   186 us     439 us      575 us
//     1000  2.0 ms     4.2 ms      5.6 ms
// Sweeping the arm costs a fixed ~45 us per cycle (forward kinematics of 21 steps and the
// planned speed) plus the discs that leave the footprint; the held arm alone cost 6.7 ms at
// 1000 tracks before the discs inside the footprint were dropped from the distances.
#include <benchmark/benchmark.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <numbers>
#include <vector>

#include "safetrack/core/arm_envelope.hpp"
#include "safetrack/core/prediction.hpp"
#include "safetrack/core/safety_decision.hpp"
#include "safetrack/robot_model/urdf_loader.hpp"
#include "safety_test_support.hpp"

namespace {

using namespace safetrack;

constexpr MonoTimeNs kCycleNs = 50'000'000;

void BM_Decide(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const int arm_case = static_cast<int>(state.range(1));
  static const robot::RobotModel model = [] {
    auto m = robot::load_urdf_file(SAFETRACK_DEMO_URDF);
    if (!m) std::fprintf(stderr, "urdf: %s\n", m.error().c_str());
    return std::move(*m);
  }();
  ArmEnvelope envelope(model, ArmEnvelopeParams{});
  PredictionParams prediction;
  prediction.max_tracks = 1024;
  SafetyDecisionParams params;
  params.max_obstacles = 1024;
  params.plan_required = false;
  const GridGeometry grid{};
  Predictor predictor(prediction, grid);
  for (int i = 0; i < n; ++i) {
    const double r = 1.5 + 5.5 * (i % 11) / 10.0;
    const double a = 2.0 * std::numbers::pi * i / n + 0.1 * (i % 11);
    const double x = r * std::cos(a);
    const double y = r * std::sin(a);
    // 3 x 3 cells around it, walking toward the robot at 1 m/s.
    const GridCell c = test::cell_at(x, y, grid);
    std::vector<GridCell> cells;
    for (int dx = -1; dx <= 1; ++dx) {
      for (int dy = -1; dy <= 1; ++dy) {
        cells.push_back(
            {static_cast<std::int16_t>(c.ix + dx), static_cast<std::int16_t>(c.iy + dy)});
      }
    }
    const double r_xy = std::hypot(x, y);
    predictor.add(
        test::make_track(static_cast<std::uint64_t>(i + 1), x, y, -x / r_xy, -y / r_xy, true),
        cells);
  }
  SafetyDecision decision(params, prediction, {}, arm_case > 0 ? &envelope : nullptr);

  // The plan: 3 s at 0.3 m/s; the six arm joints each moving at 0.5 rad/s.
  std::vector<PlannedPose> plan;
  std::vector<std::uint16_t> joints;
  std::vector<double> joint_positions;
  for (int j = 1; j <= 6; ++j) {
    joints.push_back(
        static_cast<std::uint16_t>(model.joint_index("arm_joint" + std::to_string(j))));
  }
  for (int k = 0; k <= 30; ++k) {
    const double t = 0.1 * k;
    plan.push_back({t, {0.3 * t, 0.0, 0.0}});
    for (std::size_t j = 0; j < joints.size(); ++j) joint_positions.push_back(0.3 + 0.5 * t);
  }
  std::vector<double> positions = model.zero_positions();
  for (std::uint16_t j : joints) positions[j] = 0.3;

  SafetyInput in;
  in.tracks = predictor.tracks();
  in.plan_available = true;
  in.plan = plan;
  in.velocity = {0.3, 0.0, 0.0};
  in.arm_positions = positions;
  if (arm_case == 2) {
    in.plan_joints = joints;
    in.plan_joint_positions = joint_positions;
  }
  MonoTimeNs stamp = 0;
  SafetyCommand command = SafetyCommand::kRun;
  for (auto _ : state) {
    stamp += kCycleNs;
    for (std::uint16_t j : joints) positions[j] += 0.025;  // 0.5 rad/s, measured
    in.stamp_ns = stamp;
    in.arm_stamp_ns = stamp;
    const SafetyOutput& out = decision.decide(in);
    command = out.decided_command;
    benchmark::DoNotOptimize(command);
  }
  state.counters["tracks"] = static_cast<double>(predictor.tracks().size());
}
BENCHMARK(BM_Decide)
    ->ArgNames({"tracks", "arm"})
    ->ArgsProduct({{10, 100, 1000}, {0, 1, 2}})
    ->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
