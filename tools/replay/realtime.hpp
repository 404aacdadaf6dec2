#pragma once
// safetrack-replay --realtime: the recording at its recorded timing through a running safetrackd.
// The bag's scans are served by the SICK protocol emulator (tools/sick-emulator, CoLa-B, TiM
// layout, the scan's own beam count, increment and rate) on 127.0.0.1:port, and its odometry is
// published on the daemon's DDS odometry topic (docs/DDS.md), each message when its header
// stamp comes due relative to the first served scan, stamped with the host monotonic time that
// stamp maps to. The host <-> bag mapping of every served scan (host monotonic time of its beam
// 0 as the emulator "measured" it, and the scan's header stamp) is written as JSON lines to
// `time_map_file` for safetrack-eval --rosbag --tracks FILE --time-map FILE.
#include <cstdint>
#include <string>

#include "safetrack/core/expected.hpp"
#include "safetrack/replay/bag_reader.hpp"

namespace safetrack::replay {

struct RealtimeOptions {
  std::uint16_t port{2112};
  std::string robot_id{"replay"};  ///< the daemon's robot_id (the odometry topic's key)
  std::string time_map_file;
  double wait_for_client_s{30.0};  ///< the daemon must subscribe within this
};

struct RealtimeStats {
  std::uint64_t scans_served{0};
  std::uint64_t odometry_published{0};
};

/// Serves the bag until every scan is served (or SIGINT/SIGTERM). @return an error when the
/// emulator cannot listen, DDS cannot start, or no client subscribes in time.
Expected<RealtimeStats, std::string> replay_realtime(const BagContents& bag,
                                                     const RealtimeOptions& options);

}  // namespace safetrack::replay
