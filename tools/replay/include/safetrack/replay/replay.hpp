#pragma once
// Fast, deterministic replay of a bag's scans and odometry through the daemon's pipeline: each
// LaserScan through the lidar preprocessing the drivers use (LidarPreprocessor with the mount)
// into a BatchHeader + ObstaclePoints, into core's FusionCycle with the configured parameters.
//
// Virtual time imitates the daemon's fusion loop (daemon.cpp, Daemon::fusion_loop) on the bag's
// clock (header stamps, int64 ns of ROS time):
//  - a scan's batch is stamped with its header stamp (the time of beam 0) and committed when its
//    telegram would have arrived: header stamp + the scan's duration (time_increment * (beams -
//    1); scan_time * (beams - 1) / beams without a time increment);
//  - a cycle runs at each commit (at least fusion.min_cycle_spacing_ms after the previous cycle
//    start), taking every batch committed by then, and one fallback period (1 / fusion.rate_hz)
//    after the previous cycle when nothing is committed meanwhile; the first cycle runs at the
//    first commit, the last at the last commit;
//  - each cycle's stamp is its start time; the base motion since the previous cycle is the
//    odometry pose interpolated (linearly in x, y and yaw) at the two cycle times; without
//    odometry the robot is taken as still.
// The same bag and setup give the same outputs on every run.
#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <vector>

#include "safetrack/core/expected.hpp"
#include "safetrack/core/fusion_cycle.hpp"
#include "safetrack/core/pose2d.hpp"
#include "safetrack/core/pose_history.hpp"
#include "safetrack/daemon/config.hpp"
#include "safetrack/drivers/lidar_scan.hpp"
#include "safetrack/ipc/dds/messages.hpp"
#include "safetrack/replay/bag_reader.hpp"

namespace safetrack::replay {

/// What the replay takes from the daemon's configuration.
struct ReplaySetup {
  FusionParams fusion;
  double fallback_rate_hz{20.0};     ///< fusion.rate_hz
  double min_cycle_spacing_ms{1.0};  ///< fusion.min_cycle_spacing_ms
  drivers::LidarPreprocessParams preprocess;
  drivers::SensorMount mount;
  /// >= 0: every batch is committed this long after its header stamp instead of after the
  /// scan's duration (e.g. 0.1 s: what the SICK emulator's sweep model gives a 7.5 Hz, 270 deg
  /// scan, for comparing with a daemon fed by it) [s].
  double commit_delay_s{-1.0};
};

/// The daemon's defaults, or `config`'s fusion block and the preprocessing and mount of its
/// first SICK or Hokuyo sensor (the defaults of a SICK sensor when it has none).
ReplaySetup setup_from_config(const daemon::Config& config);

/// Base pose over time, from the bag's odometry by header stamp.
class OdometryTimeline {
 public:
  explicit OdometryTimeline(const std::vector<BagOdometry>& odometry);
  /// The pose at `t_ns`, interpolated between the neighbouring messages (held before the first
  /// and after the last); identity without odometry.
  Pose2D pose_at(std::int64_t t_ns) const;
  bool empty() const { return stamps_.empty(); }

 private:
  std::vector<std::int64_t> stamps_;
  std::vector<Pose2D> poses_;
};

/// When a scan's telegram would have been committed: its stamp plus its duration [ns].
std::int64_t commit_time_ns(const LaserScanMsg& scan);

/// The batch points of one scan: ranges outside [range_min, range_max] of the message count as
/// no return (as the device would report them), then LidarPreprocessor.
class ScanConverter {
 public:
  ScanConverter(const drivers::LidarPreprocessParams& params, const drivers::SensorMount& mount);
  /// @return the points (valid until the next call) in the base frame.
  std::span<const ObstaclePoint> convert(const LaserScanMsg& scan);
  const drivers::PreprocessCounters& counters() const { return counters_; }

 private:
  drivers::LidarPreprocessor preprocessor_;
  std::vector<float> ranges_;
  std::vector<ObstaclePoint> points_;
  drivers::PreprocessCounters counters_;
};

/// The pipeline the replay drives. Every FusionCycle call of the replay is in run_cycle(), so a
/// change of FusionCycle's interface is adapted here only.
class ReplayPipeline {
 public:
  ReplayPipeline(const ReplaySetup& setup, std::size_t max_points);
  struct Batch {
    BatchHeader header;
    std::span<const ObstaclePoint> points;
  };
  /// One fusion cycle at `now_ns` with the batches committed since the previous one and the
  /// odometry received so far; fills `out` with its tracks output (stamped with the cycle's
  /// output stamp) as the daemon's publisher would.
  void run_cycle(std::int64_t now_ns, std::span<const Batch> batches, const PoseHistory& odometry,
                 ipc::dds::TracksSample& out);
  std::size_t max_tracks() const { return max_tracks_; }
  const FusionCycle& cycle() const { return cycle_; }

 private:
  FusionCycle cycle_;
  std::size_t max_tracks_;
  double cell_size_m_;
  std::vector<ipc::dds::FootprintCell> cells_;
  std::uint64_t cycles_{0};
  ipc::dds::LatencyStampsData latency_;
};

struct ReplayStats {
  std::uint64_t cycles{0};
  std::uint64_t scans{0};
  std::uint64_t fallback_cycles{0};  ///< cycles without a new batch
  std::uint64_t points{0};           ///< points fused (after preprocessing)
};

using OutputCallback = std::function<void(const ipc::dds::TracksSample&)>;

/// Runs the bag's scans and odometry (see the top of this file) and calls `on_output` with every
/// cycle's tracks. @return an error for a bag without scans or a setup it cannot run.
Expected<ReplayStats, std::string> replay_fast(const BagContents& bag, const ReplaySetup& setup,
                                               const OutputCallback& on_output);

}  // namespace safetrack::replay
