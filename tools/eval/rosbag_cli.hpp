#pragma once
// safetrack-eval --rosbag: CLEAR-MOT on a real recording (recording_eval.hpp) with the tracks of
// the fast replay in process (safetrack-replay's library) or of a tracks JSONL file.
#include <CLI/CLI.hpp>

#include <string>

#include "safetrack/replay/replay_cli.hpp"

namespace safetrack::eval {

struct RosbagEvalOptions {
  replay::ReplayOptions replay;  ///< --rosbag and the replay's options
  std::string gt_topic{"/ground_truth_people_tracks"};
  std::string filter{"every"};  ///< all, moving, dynamic_candidate, or every (one row each)
  std::string tracks_file;      ///< empty: replay in process
  std::string tracks_out;       ///< the in-process replay's tracks, to keep
  double match_distance_m{0.75};
  double sector_min_deg{-80.0};
  double sector_max_deg{12.0};
  bool include_tentative{false};
  bool json{false};
};

/// Runs the evaluation and prints the table (or JSON). @return the exit code.
int run_rosbag_eval(const RosbagEvalOptions& opt);

}  // namespace safetrack::eval
