// safetrack-eval: CLEAR-MOT metrics (MOTA, MOTP, ID switches, fragmentation, false positives,
// misses) of tracks against the simulator's ground truth (docs/EVALUATION.md).
//
// In process (no daemon, no DDS): runs scenarios through the full method and the baseline (the
// same pipeline without composite/split hypotheses and shape alignment) and prints one table:
//
//   safetrack-eval --in-process [--scenario NAME ...] [--method full|baseline|both]
//                  [--duration-s 40] [--seed 1] [--aggregate-scans K]
//
// From a recording of a daemon on the simulated robot:
//
//   safetrack-echo --topic all --timeout-s 60 > run.jsonl
//   safetrack-eval --tracks run.jsonl [--scenario NAME] [--epoch-ns N]
//
// The scenario and its time zero come from the health line in the recording ("simulated robot:
// scenario NAME, scenario time 0 at monotonic N ns"), or from --scenario/--epoch-ns, or from a
// separate --health file.
//
// Common options: --match-distance-m 0.5, --gate footprint|centre, --matching hungarian|greedy,
// --include-tentative, --region-m 7.5, --min-visible-hits 2, --skip-s 0, --json.
//
// Exit codes: 0 = evaluated; 2 = usage or input error.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "rosbag_cli.hpp"
#include "safetrack/drivers/sim/sim_world.hpp"
#include "safetrack/eval/evaluation.hpp"

namespace {

namespace eval = safetrack::eval;

constexpr int kExitOk = 0;
constexpr int kExitError = 2;

int fail(const std::string& message) {
  std::fprintf(stderr, "safetrack-eval: %s\n", message.c_str());
  return kExitError;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"safetrack-eval: CLEAR-MOT metrics of tracks against the simulator's ground truth"};
  bool in_process = false;
  std::vector<std::string> scenarios;
  std::string tracks_file;
  std::string health_file;
  std::optional<std::int64_t> epoch_ns;
  double duration_s = 40.0;
  std::uint64_t seed = 1;
  bool json = false;
  bool no_odometry_noise = false;
  double beam_divergence_rad = 0.01;
  eval::EvalParams params;
  std::string gate = "footprint";
  std::string matching = "hungarian";
  std::string method = "both";
  int aggregate_scans = safetrack::FusionParams{}.aggregate_scans;
  bool no_alignment = false;
  bool no_composites = false;
  bool no_splits = false;
  safetrack::eval::RosbagEvalOptions rosbag;

  app.add_flag("--in-process", in_process,
               "run the scenarios through the pipeline(s) in this process");
  app.add_option("--method", method, "in process: which pipeline(s) to run")
      ->check(CLI::IsMember({"full", "baseline", "both"}));
  app.add_option("--aggregate-scans", aggregate_scans,
                 "in process: batches per sensor fused together (fusion.aggregate_scans)")
      ->check(CLI::Range(1, 16));
  app.add_flag("--no-alignment", no_alignment, "in process: full method without shape alignment");
  app.add_flag("--no-composites", no_composites,
               "in process: full method without composite hypotheses");
  app.add_flag("--no-splits", no_splits, "in process: full method without split hypotheses");
  app.add_option("--scenario", scenarios,
                 "scenario(s); in process default: all. With --tracks: overrides the recording's");
  app.add_option("--tracks", tracks_file, "JSON lines of safetrack-echo (tracks, and health)");
  app.add_option("--health", health_file, "JSON lines holding the daemon's health (epoch)");
  app.add_option("--epoch-ns", epoch_ns, "monotonic ns of scenario time 0 (overrides health)");
  app.add_option("--duration-s", duration_s, "in process: scenario time simulated [s]")
      ->check(CLI::PositiveNumber);
  app.add_option("--seed", seed, "in process: seed of sensor and odometry noise");
  app.add_flag("--no-odometry-noise", no_odometry_noise, "in process: perfect odometry");
  app.add_option("--beam-divergence-rad", beam_divergence_rad,
                 "in process: lidar beam divergence (0: ideal rays) [rad]")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--match-distance-m", params.mot.match_distance_m,
                 "largest distance of a track to its object [m]")
      ->check(CLI::PositiveNumber);
  app.add_option("--gate", gate,
                 "distance of the gate: footprint (to the object's shape) or "
                 "centre (to its truth point)")
      ->check(CLI::IsMember({"footprint", "centre"}));
  app.add_option("--matching", matching, "per-frame assignment")
      ->check(CLI::IsMember({"hungarian", "greedy"}));
  app.add_flag("--include-tentative", params.include_tentative,
               "count tentative tracks as hypotheses");
  app.add_option("--region-m", params.truth.region_half_m,
                 "objects within this of the robot on both axes are evaluated [m]")
      ->check(CLI::PositiveNumber);
  app.add_option("--min-visible-hits", params.truth.min_visible_hits,
                 "lidar beams that must hit an object for it to be evaluated (0: all)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--skip-s", params.skip_s, "frames before this scenario time are not scored [s]")
      ->check(CLI::NonNegativeNumber);
  app.add_flag("--json", json, "print JSON instead of the table");
  // A real recording (docs/EVALUATION.md, "Real recordings").
  safetrack::replay::add_replay_options(app, rosbag.replay, "--rosbag", false);
  app.add_option("--gt-topic", rosbag.gt_topic, "--rosbag: leg_tracker/Person labels");
  app.add_option("--filter", rosbag.filter,
                 "--rosbag: tracks scored: all, moving, dynamic_candidate, or every (one row each)")
      ->check(CLI::IsMember({"all", "moving", "dynamic_candidate", "every"}));
  app.add_option("--tracks-out", rosbag.tracks_out, "--rosbag: keep the replay's tracks (JSONL)");
  app.add_option("--sector-deg", rosbag.sector_min_deg, "--rosbag: scored sector start [deg]");
  app.add_option("--sector-end-deg", rosbag.sector_max_deg, "--rosbag: scored sector end [deg]");
  CLI11_PARSE(app, argc, argv);

  if (!rosbag.replay.bag.empty()) {
    if (in_process) return fail("--rosbag runs the replay itself: no --in-process");
    rosbag.tracks_file = tracks_file;
    rosbag.include_tentative = params.include_tentative;
    rosbag.json = json;
    // The benchmark's 0.75 m unless given.
    if (app.count("--match-distance-m") > 0) rosbag.match_distance_m = params.mot.match_distance_m;
    return safetrack::eval::run_rosbag_eval(rosbag);
  }

  params.mot.gate = gate == "centre" ? eval::Gate::kCentre : eval::Gate::kFootprint;
  params.mot.matching = matching == "greedy" ? eval::Matching::kGreedy : eval::Matching::kHungarian;
  if (in_process == !tracks_file.empty()) {
    return fail("give exactly one of --in-process and --tracks FILE (see --help)");
  }

  std::vector<eval::ScenarioReport> reports;
  if (in_process) {
    if (scenarios.empty()) {
      for (const auto name : safetrack::sim::SimWorld::scenario_names()) {
        scenarios.emplace_back(name);
      }
    }
    eval::RunParams run;
    run.duration_s = duration_s;
    run.seed = seed;
    run.eval = params;
    run.rig.odometry_noise = !no_odometry_noise;
    for (auto& l : run.rig.lidars) l.spec.params.beam_divergence_rad = beam_divergence_rad;
    safetrack::FusionParams full = {};
    safetrack::FusionParams baseline = safetrack::FusionParams::baseline();
    full.aggregate_scans = baseline.aggregate_scans = aggregate_scans;
    full.alignment.enabled = !no_alignment;
    full.tracking.hypotheses.composite_enabled = !no_composites;
    full.tracking.hypotheses.split_enabled = !no_splits;
    std::vector<std::pair<std::string, eval::PipelineFactory>> methods;
    if (method != "baseline") methods.emplace_back("full", eval::full_pipeline(full));
    if (method != "full") methods.emplace_back("baseline", eval::baseline_pipeline(baseline));
    for (const std::string& name : scenarios) {
      for (const auto& [label, factory] : methods) {
        auto report = eval::run_scenario(name, factory, run);
        if (!report) return fail(report.error());
        report->method = label;
        reports.push_back(std::move(*report));
        if (!json) std::fprintf(stderr, "%s (%s): done\n", name.c_str(), label.c_str());
      }
    }
  } else {
    std::ifstream in(tracks_file);
    if (!in) return fail("cannot open " + tracks_file);
    auto log = eval::read_track_log(in);
    if (!log) return fail(tracks_file + ": " + log.error());
    std::optional<eval::SimInfo> sim = log->sim;
    if (!health_file.empty()) {
      std::ifstream h(health_file);
      if (!h) return fail("cannot open " + health_file);
      auto hlog = eval::read_track_log(h);
      if (!hlog) return fail(health_file + ": " + hlog.error());
      if (hlog->sim) sim = hlog->sim;
    }
    if (scenarios.size() > 1) return fail("--tracks takes one --scenario");
    const std::string scenario = !scenarios.empty() ? scenarios.front()
                                 : sim              ? sim->scenario
                                                    : std::string();
    if (scenario.empty()) {
      return fail("no scenario: give --scenario or record the daemon's health topic too");
    }
    if (!epoch_ns && !sim) {
      return fail("no scenario time zero: give --epoch-ns or record the daemon's health topic");
    }
    const std::int64_t epoch = epoch_ns ? *epoch_ns : sim->epoch_ns;
    const eval::SimRig rig = eval::SimRig::demo_robot();
    std::vector<eval::LidarSpec> lidars;
    for (const auto& l : rig.lidars) lidars.push_back(l.spec);
    auto report = eval::evaluate_log(scenario, epoch, log->frames, params, lidars);
    if (!report) return fail(report.error());
    reports.push_back(std::move(*report));
  }
  if (json) {
    std::cout << eval::format_json(reports, params) << '\n';
  } else {
    std::cout << eval::format_table(reports);
  }
  return kExitOk;
}
