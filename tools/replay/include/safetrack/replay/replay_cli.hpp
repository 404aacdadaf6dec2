#pragma once
// The command-line part both safetrack-replay and safetrack-eval --rosbag share: which bag and
// topics, the config, the mount; loading them into a ReplaySetup; the fast replay into JSON lines.
#include <CLI/CLI.hpp>

#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "safetrack/core/expected.hpp"
#include "safetrack/replay/bag_reader.hpp"
#include "safetrack/replay/replay.hpp"

namespace safetrack::replay {

struct ReplayOptions {
  std::string bag;
  std::string scan_topic{"/scan"};
  std::string odom_topic{"/odom"};  ///< "none": no odometry
  std::string config;
  bool mount_from_tf{false};
  std::vector<double> mount;  ///< x y z yaw_deg
  std::string base_frame{"base_link"};
};

/// Adds `bag_flag` (the bag; required when `bag_required`), --scan-topic, --odom-topic,
/// --config, --mount-from-tf, --mount, --base-frame.
void add_replay_options(CLI::App& app, ReplayOptions& opt, const std::string& bag_flag = "--bag",
                        bool bag_required = true);

/// A bag read and a setup ready to replay.
struct LoadedReplay {
  BagContents bag;
  ReplaySetup setup;
  std::string scan_frame;  ///< frame_id of the first scan
};

/// Reads the bag (with `ground_truth_topic` too when not empty) and the config (the daemon's
/// loader; the daemon's defaults without one); the mount from --mount-from-tf, else --mount,
/// else the config's first lidar.
Expected<LoadedReplay, std::string> load_setup(const ReplayOptions& opt,
                                               const std::string& ground_truth_topic = {});

/// replay_fast() writing each output as one JSON line (safetrack-echo's form) to `out`.
Expected<ReplayStats, std::string> run_fast_to(const LoadedReplay& loaded, std::ostream& out);

/// Prints "<program>: message" to stderr; @return exit code 2.
int fail(const std::string& message, const char* program = "safetrack-replay");

}  // namespace safetrack::replay
