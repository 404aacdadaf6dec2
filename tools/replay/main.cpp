// safetrack-replay: a ROS 1 bag's LaserScan and Odometry topics through safetrack's pipeline
// (docs/EVALUATION.md, "Real recordings").
//
//   safetrack-replay --bag FILE --scan-topic T [--odom-topic T] [--mount-from-tf |
//                    --mount X Y Z YAW_DEG] [--config safetrack.yaml] --fast --out tracks.jsonl
//
// --fast: in process, as fast as possible and deterministic (tools/replay/.../replay.hpp): one
// JSON line per tracks output, in safetrack-echo's form; stamps are the bag's header stamps
// (ROS time) as int64 ns.
//
// Exit codes: 0 = replayed; 2 = usage or input error.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <fstream>
#include <iostream>

#include "safetrack/replay/replay_cli.hpp"

int main(int argc, char** argv) {
  CLI::App app{"safetrack-replay: a ROS 1 bag's scans and odometry through safetrack's pipeline"};
  safetrack::replay::ReplayOptions opt;
  bool fast = false;
  bool realtime = false;
  std::string out_file;
  safetrack::replay::add_replay_options(app, opt);
  app.add_flag("--fast", fast, "in process, as fast as possible, deterministic (the default)");
  app.add_flag("--realtime", realtime, "at the recorded timing through a running safetrackd");
  app.add_option("--out", out_file, "tracks as JSON lines (safetrack-echo's form); - = stdout")
      ->required();
  CLI11_PARSE(app, argc, argv);
  if (fast && realtime) return safetrack::replay::fail("give one of --fast and --realtime");
  if (realtime) {
    return safetrack::replay::fail("--realtime is not available in this build yet");
  }
  auto setup = safetrack::replay::load_setup(opt);
  if (!setup) return safetrack::replay::fail(setup.error());
  std::ofstream file;
  std::ostream* out = &std::cout;
  if (out_file != "-") {
    file.open(out_file);
    if (!file) return safetrack::replay::fail("cannot write " + out_file);
    out = &file;
  }
  auto stats = safetrack::replay::run_fast_to(*setup, *out);
  if (!stats) return safetrack::replay::fail(stats.error());
  out->flush();
  if (!*out) return safetrack::replay::fail("write error on " + out_file);
  const auto& m = setup->setup.mount;
  std::fprintf(stderr,
               "safetrack-replay: %llu scans, %llu points fused, %llu cycles (%llu without a new "
               "scan); mount x %.4f y %.4f z %.4f m yaw %.2f deg\n",
               static_cast<unsigned long long>(stats->scans),
               static_cast<unsigned long long>(stats->points),
               static_cast<unsigned long long>(stats->cycles),
               static_cast<unsigned long long>(stats->fallback_cycles), m.x_m, m.y_m, m.z_m,
               m.yaw_rad * 180.0 / 3.14159265358979323846);
  for (const auto& [topic, count] : setup->bag.counts) {
    std::fprintf(stderr, "safetrack-replay: %s: %llu messages, %llu malformed (skipped)\n",
                 topic.c_str(), static_cast<unsigned long long>(count.messages),
                 static_cast<unsigned long long>(count.malformed));
  }
  return 0;
}
