#pragma once
// Evaluating a tracker on the simulated scenarios, two ways, with the same metrics:
//
//  - in process: run_scenario() runs a scenario through a fresh pipeline with run_simulation()
//    (simulation.hpp: the simulated lidars at their own rates and odometry, the pipeline at the
//    fusion rate) and scores every cycle's tracks; no daemon, no DDS. The pipeline is anything
//    with FusionCycle's interface, so the full method and the baseline (FusionParams::baseline())
//    compare on the same runs.
//  - from a recording: evaluate_log() scores the JSON lines of `safetrack-echo --topic tracks`
//    recorded from a daemon running the simulated robot, given the scenario and its time zero.
//
// Both score a frame as follows: ground truth at scenario time (stamp - epoch) in the robot frame
// of that time (GroundTruth), hypotheses = confirmed and coasting tracks (tentative ones are not
// reported as certain; include_tentative adds them), CLEAR-MOT (clear_mot.hpp).
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "safetrack/core/expected.hpp"
#include "safetrack/core/fusion_cycle.hpp"
#include "safetrack/core/track.hpp"
#include "safetrack/eval/clear_mot.hpp"
#include "safetrack/eval/ground_truth.hpp"
#include "safetrack/eval/simulation.hpp"
#include "safetrack/eval/track_log.hpp"

namespace safetrack::eval {

/// Makes a fresh pipeline for one run, for sensors with the given batch capacities.
using PipelineFactory = std::function<std::unique_ptr<TrackingPipeline>(
    std::span<const std::size_t> max_points_per_sensor)>;

/// A factory for `Cycle(params, max_points_per_sensor)`.
template <typename Cycle, typename Params>
PipelineFactory make_pipeline_factory(const Params& params) {
  return [params](std::span<const std::size_t> max_points) {
    return std::make_unique<CyclePipeline<Cycle>>(params, max_points);
  };
}

/// The full method: FusionCycle with `params` (default: every step on).
PipelineFactory full_pipeline(const FusionParams& params = {});
/// The baseline: the same FusionCycle without composite/split hypotheses and shape alignment.
PipelineFactory baseline_pipeline(const FusionParams& params = FusionParams::baseline());

struct EvalParams {
  MotParams mot;
  TruthParams truth;
  bool include_tentative{false};  ///< count tentative tracks as hypotheses too
  double skip_s{0.0};             ///< frames before this scenario time are not scored [s]
};

struct RunParams {
  double duration_s{40.0};  ///< scenario time simulated [s]
  std::uint64_t seed{1};    ///< sensor noise and odometry noise
  SimRig rig{SimRig::demo_robot()};
  EvalParams eval;
};

struct ScenarioReport {
  std::string scenario;
  std::string method;  ///< which pipeline ("full", "baseline", or empty for a recording)
  MotSummary mot;
  std::uint64_t hidden_object_frames{0};  ///< in the region but seen by no lidar (don't care)
  double duration_s{0.0};                 ///< scenario time scored [s]
  double mean_tracks{0.0};                ///< hypotheses per scored frame
  double pipeline_ms_per_cycle{0.0};      ///< mean wall time of one pipeline cycle (in process)
};

/// Runs `scenario` in process through a fresh pipeline from `factory` and scores every cycle.
/// @return an error for an unknown scenario.
Expected<ScenarioReport, std::string> run_scenario(std::string_view scenario,
                                                   const PipelineFactory& factory,
                                                   const RunParams& params = {});

/// Scores recorded frames against `scenario`, whose time zero is `epoch_ns` (monotonic).
/// `lidars` decide visibility (default: the demo robot's).
Expected<ScenarioReport, std::string> evaluate_log(std::string_view scenario, MonoTimeNs epoch_ns,
                                                   std::span<const TrackFrame> frames,
                                                   const EvalParams& params,
                                                   std::span<const LidarSpec> lidars);

/// Scores one frame: the tracks as hypotheses (per include_tentative) against `gt`.
void score_frame(MotAccumulator& acc, std::span<const GtObject> gt, std::span<const Track> tracks,
                 bool include_tentative);

/// The result table, one row per (scenario, class): MOTA, MOTP, IDSW, FRAG, FP, FN, ...
std::string format_table(std::span<const ScenarioReport> reports);
/// The same as one JSON document.
std::string format_json(std::span<const ScenarioReport> reports, const EvalParams& params);

}  // namespace safetrack::eval
