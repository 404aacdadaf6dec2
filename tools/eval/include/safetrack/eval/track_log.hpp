#pragma once
// Recorded track output: the JSON lines safetrack-echo prints (tools/echo/echo_json.cpp), one
// sample per line. Lines of topic "safetrack/tracks" become frames; a "safetrack/health" line
// whose assumptions state the simulated world ("simulated robot: scenario NAME, scenario time 0
// at monotonic N ns", written by safetrackd) gives the scenario and its time zero. Other lines
// and lines that are not JSON are counted and skipped.
#include <cstdint>
#include <istream>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "safetrack/core/expected.hpp"
#include "safetrack/core/track.hpp"
#include "safetrack/core/types.hpp"

namespace safetrack::eval {

struct LoggedTrack {
  std::uint64_t id{0};
  double x_m{0.0};
  double y_m{0.0};
  bool is_moving{false};
  TrackState state{TrackState::kConfirmed};
  double vx_mps{0.0};  ///< 0 when the line has none
  double vy_mps{0.0};
  /// The track's "dynamic_candidate" flag; nothing when the line has no such field.
  std::optional<bool> dynamic_candidate;
};

struct TrackFrame {
  MonoTimeNs stamp_ns{0};
  /// The acquisition stamp of the newest batch behind this output (latency.acquired_ns); 0 when
  /// the line does not say.
  MonoTimeNs acquired_ns{0};
  std::vector<LoggedTrack> tracks;
};

/// The simulated world a daemon ran, as its health assumptions state it.
struct SimInfo {
  std::string scenario;
  MonoTimeNs epoch_ns{0};  ///< monotonic time of scenario time 0
};

struct TrackLog {
  std::vector<TrackFrame> frames;  ///< in file order
  std::optional<SimInfo> sim;      ///< from the first health line that states it
  std::size_t skipped_lines{0};    ///< not JSON, or of another topic
};

/// Parses "simulated robot: scenario NAME, scenario time 0 at monotonic N ns".
std::optional<SimInfo> parse_sim_assumption(std::string_view text);

/// Reads JSON lines. @return an error naming the line for a tracks line with missing fields.
Expected<TrackLog, std::string> read_track_log(std::istream& in);

}  // namespace safetrack::eval
