#include "safetrack/replay/replay.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <variant>

#include "snapshot.hpp"  // daemon: to_track_data, the publisher's track conversion

namespace safetrack::replay {
namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;

}  // namespace

ReplaySetup setup_from_config(const daemon::Config& config) {
  ReplaySetup s;
  s.fusion = config.fusion.fusion_params();
  s.fallback_rate_hz = config.fusion.rate_hz;
  s.min_cycle_spacing_ms = config.fusion.min_cycle_spacing_ms;
  s.preprocess = daemon::SickConfig{}.preprocess;
  for (const daemon::SensorConfig& sc : config.sensors) {
    const drivers::LidarPreprocessParams* p = nullptr;
    if (const auto* sick = std::get_if<daemon::SickConfig>(&sc.driver)) p = &sick->preprocess;
    if (const auto* hokuyo = std::get_if<daemon::HokuyoConfig>(&sc.driver)) {
      p = &hokuyo->preprocess;
    }
    if (p == nullptr) continue;
    s.preprocess = *p;
    s.mount = {sc.mount.x_m, sc.mount.y_m, sc.mount.z_m, sc.mount.yaw_deg * kDegToRad};
    break;
  }
  return s;
}

OdometryTimeline::OdometryTimeline(const std::vector<BagOdometry>& odometry) {
  std::vector<const BagOdometry*> sorted;
  sorted.reserve(odometry.size());
  for (const BagOdometry& o : odometry) sorted.push_back(&o);
  std::stable_sort(sorted.begin(), sorted.end(), [](const BagOdometry* a, const BagOdometry* b) {
    return a->msg.header.stamp_ns < b->msg.header.stamp_ns;
  });
  for (const BagOdometry* o : sorted) {
    if (!stamps_.empty() && o->msg.header.stamp_ns == stamps_.back()) continue;  // a repeat
    stamps_.push_back(o->msg.header.stamp_ns);
    poses_.push_back({o->msg.x_m, o->msg.y_m, o->msg.yaw_rad});
  }
}

Pose2D OdometryTimeline::pose_at(std::int64_t t_ns) const {
  if (stamps_.empty()) return {};
  if (t_ns <= stamps_.front()) return poses_.front();
  if (t_ns >= stamps_.back()) return poses_.back();
  const auto it = std::upper_bound(stamps_.begin(), stamps_.end(), t_ns);
  const std::size_t k = static_cast<std::size_t>(it - stamps_.begin());
  const Pose2D& a = poses_[k - 1];
  const Pose2D& b = poses_[k];
  const double f =
      static_cast<double>(t_ns - stamps_[k - 1]) / static_cast<double>(stamps_[k] - stamps_[k - 1]);
  return interpolate_pose(a, b, f);
}

std::int64_t commit_time_ns(const LaserScanMsg& scan) {
  const double beams = static_cast<double>(scan.ranges.size());
  double duration_s = 0.0;
  if (scan.time_increment > 0.0F && beams > 1.0) {
    duration_s = static_cast<double>(scan.time_increment) * (beams - 1.0);
  } else if (scan.scan_time > 0.0F && beams > 0.0) {
    duration_s = static_cast<double>(scan.scan_time) * (beams - 1.0) / beams;
  }
  duration_s = std::clamp(duration_s, 0.0, 1.0);  // a broken header cannot stall the replay
  return scan.header.stamp_ns + static_cast<std::int64_t>(std::llround(duration_s * 1e9));
}

ScanConverter::ScanConverter(const drivers::LidarPreprocessParams& params,
                             const drivers::SensorMount& mount)
    : preprocessor_(params, mount) {}

std::span<const ObstaclePoint> ScanConverter::convert(const LaserScanMsg& scan) {
  ranges_.resize(scan.ranges.size());
  points_.resize(scan.ranges.size());
  const float lo = scan.range_min;
  const float hi = scan.range_max > 0.0F ? scan.range_max : std::numeric_limits<float>::max();
  for (std::size_t i = 0; i < scan.ranges.size(); ++i) {
    const float r = scan.ranges[i];
    ranges_[i] = r >= lo && r <= hi ? r : std::numeric_limits<float>::quiet_NaN();
  }
  drivers::LidarScan s;
  s.stamp_ns = scan.header.stamp_ns;
  s.angle_min_rad = scan.angle_min;
  s.angle_increment_rad = scan.angle_increment;
  s.time_increment_s = scan.time_increment;
  s.ranges_m = ranges_;
  s.intensities = scan.intensities;
  const std::size_t n = preprocessor_.run(s, points_, counters_);
  return std::span<const ObstaclePoint>(points_).first(n);
}

namespace {
constexpr std::size_t kMaxFootprintCells = 16384;  // the daemon's kMaxSnapshotCells
// Odometry poses kept for the fusion cycle: 10 s of a 100 Hz odometry, far beyond max_batch_age_s.
constexpr std::size_t kOdometryHistory = 1024;
}  // namespace

ReplayPipeline::ReplayPipeline(const ReplaySetup& setup, std::size_t max_points)
    : cycle_(setup.fusion, std::span<const std::size_t>(&max_points, 1)),
      max_tracks_(static_cast<std::size_t>(std::max(1, setup.fusion.tracking.max_tracks))),
      cell_size_m_(setup.fusion.grid.resolution_m),
      cells_(kMaxFootprintCells) {}

void ReplayPipeline::run_cycle(std::int64_t now_ns, std::span<const Batch> batches,
                               const PoseHistory& odometry, ipc::dds::TracksSample& out) {
  // As the daemon's fusion loop: every pending batch, then one finish at the cycle's start.
  cycle_.begin();
  // As the daemon's: the stages of the newest batch so far (a cycle without one keeps them).
  ipc::dds::LatencyStampsData& latency = latency_;
  for (const Batch& b : batches) {
    cycle_.add_batch(b.header, b.points);
    if (b.header.stamp_ns >= latency.acquired_ns) {
      latency.sensor_index = b.header.sensor_index;
      latency.acquired_ns = b.header.stamp_ns;
      latency.received_ns = b.header.received_ns;
      latency.committed_ns = b.header.committed_ns;
    }
  }
  cycle_.finish(now_ns, odometry);
  ++cycles_;
  const std::int64_t stamp_ns = cycle_.output_stamp_ns();
  // As the daemon's publisher: the snapshot's tracks as the tracks topic carries them.
  latency.cycle_start_ns = latency.cycle_end_ns = latency.decided_ns = now_ns;
  out.clear();
  out.set_stamp(stamp_ns, cycles_);
  const double origin = -0.5 * cycle_.grid().cells_per_side() * cell_size_m_;
  out.set_grid({cell_size_m_, origin, origin});
  out.set_latency(latency);
  std::size_t cells_used = 0;
  std::size_t count = 0;
  for (const Track& t : cycle_.tracks()) {
    if (count++ == max_tracks_) break;
    const std::span<const GridCell> fp = cycle_.footprint(t);
    const std::size_t n = std::min(fp.size(), cells_.size() - cells_used);
    for (std::size_t k = 0; k < n; ++k) cells_[k] = {fp[k].ix, fp[k].iy};
    cells_used += n;
    if (!out.add_track(daemon::to_track_data(t, stamp_ns), {cells_.data(), n})) break;
  }
}

Expected<ReplayStats, std::string> replay_fast(const BagContents& bag, const ReplaySetup& setup,
                                               const OutputCallback& on_output) {
  if (bag.scans.empty()) return Unexpected{std::string("the bag holds no scans on the topic")};
  if (!(setup.fallback_rate_hz > 0.0)) {
    return Unexpected{std::string("fusion.rate_hz must be > 0")};
  }
  // Scans in commit order (record order breaks ties).
  std::vector<std::pair<std::int64_t, std::size_t>> commits;
  std::size_t max_beams = 1;
  for (std::size_t i = 0; i < bag.scans.size(); ++i) {
    const LaserScanMsg& scan = bag.scans[i].msg;
    commits.emplace_back(setup.commit_delay_s >= 0.0
                             ? scan.header.stamp_ns + static_cast<std::int64_t>(
                                                          std::llround(setup.commit_delay_s * 1e9))
                             : commit_time_ns(scan),
                         i);
    max_beams = std::max(max_beams, bag.scans[i].msg.ranges.size());
  }
  std::stable_sort(commits.begin(), commits.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });

  ScanConverter converter(setup.preprocess, setup.mount);
  ReplayPipeline pipeline(setup, max_beams);
  ipc::dds::TracksSample sample(pipeline.max_tracks(), kMaxFootprintCells);
  const auto period_ns = static_cast<std::int64_t>(std::llround(1e9 / setup.fallback_rate_hz));
  const auto spacing_ns = static_cast<std::int64_t>(std::llround(setup.min_cycle_spacing_ms * 1e6));

  // Batches of one cycle: their points are copied, as the ring slots hold them.
  std::vector<std::vector<ObstaclePoint>> points;
  std::vector<ReplayPipeline::Batch> batches;
  ReplayStats stats;
  std::size_t next = 0;
  std::uint64_t sequence = 0;
  std::int64_t previous_ns = 0;
  bool first = true;
  std::int64_t fallback_deadline_ns = commits.front().first;
  PoseHistory history(kOdometryHistory);
  std::size_t next_odometry = 0;
  while (next < commits.size()) {
    std::int64_t now = std::min(commits[next].first, fallback_deadline_ns);
    if (!first) now = std::max(now, previous_ns + spacing_ns);
    points.clear();
    batches.clear();
    while (next < commits.size() && commits[next].first <= now) {
      const BagScan& scan = bag.scans[commits[next].second];
      const std::span<const ObstaclePoint> p = converter.convert(scan.msg);
      points.emplace_back(p.begin(), p.end());
      BatchHeader h;
      h.sequence = sequence++;
      h.stamp_ns = scan.msg.header.stamp_ns;
      h.point_count = static_cast<std::uint32_t>(p.size());
      h.sensor_index = 0;
      h.kind = SensorKind::kLidar2D;
      h.received_ns = h.committed_ns = commits[next].first;
      batches.push_back({h, {}});
      stats.points += p.size();
      ++stats.scans;
      ++next;
    }
    for (std::size_t k = 0; k < batches.size(); ++k) batches[k].points = points[k];
    if (batches.empty()) ++stats.fallback_cycles;
    // The odometry the daemon would have received by now (its input thread hands every sample
    // on; the fusion thread keeps them in a PoseHistory).
    while (next_odometry < bag.odometry.size() &&
           bag.odometry[next_odometry].msg.header.stamp_ns <= now) {
      const OdometryMsg& o = bag.odometry[next_odometry++].msg;
      (void)history.push(o.header.stamp_ns, Pose2D{o.x_m, o.y_m, o.yaw_rad});
    }
    pipeline.run_cycle(now, batches, history, sample);
    on_output(sample);
    ++stats.cycles;
    previous_ns = now;
    first = false;
    fallback_deadline_ns = now + period_ns;
  }
  return stats;
}

}  // namespace safetrack::replay
