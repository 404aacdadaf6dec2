#pragma once
// safetrack-latency live: per-stage latency of the daemon's outputs from their LatencyStamps.
#include <atomic>
#include <cstdint>
#include <string>

#include "safetrack/ipc/dds/messages.hpp"
#include "safetrack/tools/latency/stats.hpp"

namespace safetrack::tools::latency {

/// Host CLOCK_MONOTONIC [ns] (the clock every LatencyStamps field uses).
std::int64_t mono_now_ns();

/// The stamps of `l`, with `taken_ns` the time this subscriber took the sample.
Stamps to_stamps(const ipc::dds::LatencyStampsData& l, std::int64_t taken_ns);

struct LiveOptions {
  std::string robot_id;  ///< empty: every robot
  std::uint32_t domain{0};
  double duration_s{0.0};  ///< 0 = until a signal
  double refresh_s{1.0};   ///< terminal refresh period (only on a terminal)
  std::string json_path;
  std::string svg_path;
};

/// Runs until `stop` or the duration. @return 0, or 2 on a DDS or file error.
int run_live(const LiveOptions& options, const std::atomic<bool>& stop);

}  // namespace safetrack::tools::latency
