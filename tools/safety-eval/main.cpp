// safetrack-safety-eval: the safety scenarios through the whole pipeline in process (FusionCycle,
// Predictor, SafetyDecision) against the simulator's ground truth (docs/SAFETY.md). Each scenario
// runs twice: with prediction and with assume_stationary (the classical comparison).
//
//   safetrack-safety-eval [--scenario NAME ...] [--method both|prediction|stationary]
//                         [--duration-s 0 (scenario default)] [--seed 1] [--no-odometry-noise]
//                         [--human-speed-floor-mps 1.6] [--closed-loop] [--json] [--trace]
//                         [--no-occupancy-backstop] [--speed-confidence-sigmas 2]
//                         [--intrusion-distance-m C]
//
// Open loop (default): the command is applied to nothing, the simulated robot keeps its scripted
// motion. --closed-loop: the simulated robot obeys every command (safety_eval.hpp).
// Exit codes: 0 = evaluated; 2 = usage or input error.
#include <CLI/CLI.hpp>
#include <algorithm>

#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include "safetrack/safety_eval/safety_eval.hpp"

namespace {

namespace se = safetrack::safety_eval;

constexpr int kExitOk = 0;
constexpr int kExitError = 2;

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "safetrack-safety-eval: safety commands of the in-process pipeline on the simulated "
      "scenarios, scored against ground truth (open loop, or --closed-loop)"};
  std::vector<std::string> scenarios;
  std::string method = "both";
  double duration_s = 0.0;
  std::uint64_t seed = 1;
  bool no_odometry_noise = false;
  bool json = false;
  bool trace = false;
  bool closed_loop = false;
  double human_speed_floor_mps = safetrack::SafetyDecisionParams{}.human_speed_floor_mps;
  app.add_option("--scenario", scenarios,
                 "scenario(s) to run (default: crossing handover walk_past clutter static_only)");
  app.add_option("--method", method, "with prediction, assume_stationary, or both")
      ->check(CLI::IsMember({"both", "prediction", "stationary"}));
  app.add_option("--duration-s", duration_s,
                 "scenario time simulated; 0: each scenario's default [s]")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--seed", seed, "sensor and odometry noise seed");
  app.add_option("--human-speed-floor-mps", human_speed_floor_mps,
                 "decision's human speed floor (ISO/TS 15066: 1.6; lower is a sensitivity study, "
                 "not ISO) [m/s]")
      ->check(CLI::Range(0.0, 10.0));
  double reference_speed_mps = 0.0;
  app.add_option("--reference-speed-mps", reference_speed_mps,
                 "decision's reference speed of the SLOW scale (0: the current speed; the robot's "
                 "top speed for a controller that scales its commanded speed) [m/s]")
      ->check(CLI::Range(0.0, 20.0));
  bool no_occupancy_backstop = false;
  app.add_flag("--no-occupancy-backstop", no_occupancy_backstop,
               "decide on the tracks alone, without the grid's raw occupied cells (comparison)");
  double speed_confidence_sigmas = safetrack::SafetyDecisionParams{}.speed_confidence_sigmas;
  app.add_option("--speed-confidence-sigmas", speed_confidence_sigmas,
                 "decision's v_h >= tracked speed + this many velocity sigmas (0: the tracked "
                 "speed of moving tracks only, as before) [1]")
      ->check(CLI::Range(0.0, 10.0));
  double intrusion_distance_m = -1.0;
  app.add_option("--intrusion-distance-m", intrusion_distance_m,
                 "decision's intrusion distance C (default: ISO 13855 from the rig's lidar "
                 "heights) [m]")
      ->check(CLI::Range(0.0, 5.0));
  app.add_flag("--no-odometry-noise", no_odometry_noise, "odometry is the true pose");
  app.add_flag("--closed-loop", closed_loop,
               "the simulated robot obeys the commands (braking at the decision's deceleration "
               "after its reaction time); default: open loop");
  app.add_flag("--json", json, "print JSON instead of the table");
  app.add_flag("--trace", trace, "print every cycle of every run (to stderr), then the table");
  CLI11_PARSE(app, argc, argv);

  if (scenarios.empty()) {
    for (const auto name : se::safety_scenarios()) scenarios.emplace_back(name);
  }
  se::SafetyRunParams params;
  params.duration_s = duration_s;
  params.seed = seed;
  params.rig.odometry_noise = !no_odometry_noise;
  params.keep_trace = trace;
  params.closed_loop = closed_loop;
  params.decision.human_speed_floor_mps = human_speed_floor_mps;
  params.decision.reference_speed_mps = reference_speed_mps;
  params.decision.speed_confidence_sigmas = speed_confidence_sigmas;
  // As the daemon's configuration: ISO 13855 from the lidars' mounting heights unless given.
  std::vector<double> lidar_heights;
  for (const auto& lidar : params.rig.lidars) lidar_heights.push_back(lidar.spec.mount.z_m);
  params.decision.intrusion_distance_m =
      intrusion_distance_m >= 0.0 ? intrusion_distance_m
                                  : safetrack::standard_intrusion_distance_m(lidar_heights);
  // As the daemon's configuration: the longest lidar period is the detection delay in T_r.
  for (const auto& lidar : params.rig.lidars) {
    params.decision.detection_time_s =
        std::max(params.decision.detection_time_s, 1.0 / lidar.rate_hz);
  }
  params.occupancy_backstop = !no_occupancy_backstop;
  std::vector<bool> runs;
  if (method != "stationary") runs.push_back(false);
  if (method != "prediction") runs.push_back(true);

  std::vector<se::SafetyReport> reports;
  for (const std::string& name : scenarios) {
    for (const bool stationary : runs) {
      se::SafetyRunParams p = params;
      p.decision.assume_stationary = stationary;
      auto r = se::run_safety_scenario(name, p);
      if (!r) {
        std::fprintf(stderr, "safetrack-safety-eval: %s\n", r.error().c_str());
        return kExitError;
      }
      if (trace) std::cerr << se::format_trace(*r);
      r->trace.clear();
      reports.push_back(std::move(*r));
    }
  }
  std::cout << (json ? se::format_json(reports, params) + "\n" : se::format_table(reports));
  return kExitOk;
}
