#include "safetrack/core/fusion_cycle.hpp"

#include <algorithm>
#include <cmath>

#include "safetrack/core/hypotheses.hpp"
#include "safetrack/core/kalman_cv.hpp"

namespace safetrack {
namespace {

bool is_identity(const Pose2D& T) {
  return T.x_m == 0.0 && T.y_m == 0.0 && T.yaw_rad == 0.0;
}

}  // namespace

FusionCycle::FusionCycle(const FusionParams& params,
                         std::span<const std::size_t> max_points_per_sensor)
    : params_(params),
      grid_(params.grid),
      clustering_(params.clustering, grid_.cells_per_side()),
      tracker_(params.tracking, params.clustering.max_clusters,
               grid_.cells_per_side() * grid_.cells_per_side(), params.grid),
      aligner_(params.alignment),
      own_odometry_(8) {
  params_.aggregate_scans = std::max(params_.aggregate_scans, 1);
  slots_ = static_cast<std::size_t>(params_.aggregate_scans) + kPendingSlots;
  const std::size_t sensors = std::min(max_points_per_sensor.size(), kMaxSensors);
  std::size_t largest = 0;
  held_.resize(sensors * slots_);
  next_slot_.assign(sensors, 0);
  order_.reserve(held_.size());
  for (std::size_t i = 0; i < sensors; ++i) {
    for (std::size_t j = 0; j < slots_; ++j) {
      held_[i * slots_ + j].points.reserve(max_points_per_sensor[i]);
    }
    largest = std::max(largest, max_points_per_sensor[i]);
  }
  scratch_.reserve(largest);
  const auto cells = static_cast<std::size_t>(grid_.cells_per_side()) *
                     static_cast<std::size_t>(grid_.cells_per_side());
  output_tracks_.reserve(static_cast<std::size_t>(std::max(params.tracking.max_tracks, 1)));
  output_cells_.reserve(2 * cells);  // the tracker's footprint capacity
  output_centres_.reserve(cells);
  if (params_.alignment.enabled) tracker_.set_shape_aligner(&aligner_);
}

void FusionCycle::begin() {
  stats_.batches = 0;
  stats_.points = 0;
  stats_.updates = 0;
  fused_mask_ = 0;
}

void FusionCycle::add_batch(const BatchHeader& header, std::span<const ObstaclePoint> points) {
  ++stats_.batches;
  if (header.sensor_index >= next_slot_.size()) {
    ++stats_.unknown_sensor;
    return;
  }
  std::uint32_t& slot = next_slot_[header.sensor_index];
  HeldBatch& held = held_[header.sensor_index * slots_ + slot];
  slot = static_cast<std::uint32_t>((slot + 1) % slots_);
  if (held.valid && held.pending) ++stats_.superseded_batches;
  const std::size_t n = std::min(points.size(), held.points.capacity());
  stats_.truncated_points += points.size() - n;
  held.points.assign(points.begin(), points.begin() + static_cast<std::ptrdiff_t>(n));
  held.stamp_ns = header.stamp_ns;
  held.valid = true;
  held.pending = true;
}

void FusionCycle::finish(MonoTimeNs stamp_ns, const Pose2D& T_prev_curr) {
  own_pose_ = compose(own_pose_, T_prev_curr);
  if (!own_odometry_.empty() && stamp_ns <= own_odometry_.newest().stamp_ns) {
    own_odometry_.clear();  // a stamp that went back: start the poses again
  }
  own_odometry_.push(stamp_ns, own_pose_);
  finish(stamp_ns, own_odometry_);
}

void FusionCycle::finish(MonoTimeNs stamp_ns, const PoseHistory& odometry) {
  // The new batches in time order (ties: sensor order); at most held_.size().
  order_.clear();
  for (std::size_t b = 0; b < held_.size(); ++b) {
    if (held_[b].valid && held_[b].pending) order_.push_back(static_cast<std::uint32_t>(b));
  }
  std::sort(order_.begin(), order_.end(), [this](std::uint32_t a, std::uint32_t b) {
    return held_[a].stamp_ns != held_[b].stamp_ns ? held_[a].stamp_ns < held_[b].stamp_ns : a < b;
  });
  const auto max_age_ns = static_cast<MonoTimeNs>(params_.max_batch_age_s * 1e9);
  if (!have_update_ && !order_.empty()) {
    // Start-up: tracks are born from the whole picture, not from the half the first sensor to
    // deliver sees (a static object first seen in part keeps that part's position: the shape
    // aligner's reference latch). So the first update waits until every sensor has delivered a
    // batch, or the oldest would soon age out, and then fuses them all at the newest stamp.
    bool all = true;
    for (std::size_t i = 0; i < next_slot_.size(); ++i) {
      bool any = false;
      for (std::size_t j = 0; j < slots_; ++j) any = any || held_[i * slots_ + j].valid;
      all = all && any;
    }
    if (!all && stamp_ns - held_[order_.front()].stamp_ns < max_age_ns / 2) order_.clear();
  }
  for (std::size_t k = 0; k < order_.size();) {
    const MonoTimeNs s = held_[order_[k]].stamp_ns;
    std::size_t end = k;
    // The first update of all takes every batch so far, at the newest stamp (see start-up).
    const MonoTimeNs at = have_update_ ? s : held_[order_.back()].stamp_ns;
    for (; end < order_.size() && (held_[order_[end]].stamp_ns == s || !have_update_); ++end) {
      held_[order_[end]].pending = false;
    }
    const std::size_t group = end - k;
    k = end;
    if (have_update_ && s <= last_update_ns_) {
      // Late: held, and fused into later updates at its own stamp while younger than
      // max_batch_age_s there (one further behind is never fused).
      stats_.late_batches += group;
      continue;
    }
    update_at(at, odometry);
  }
  output_stamp_ns_ = std::max(stamp_ns, last_update_ns_);
  predict_output(odometry);
  ++stats_.cycle;
  stats_.clusters = static_cast<std::uint32_t>(clustering_.clusters().size());
  stats_.tracks = static_cast<std::uint32_t>(output_tracks_.size());
}

void FusionCycle::build_grid(MonoTimeNs s, const PoseHistory& odometry) {
  const auto max_age_ns = static_cast<MonoTimeNs>(params_.max_batch_age_s * 1e9);
  const std::optional<Pose2D> pose_s = odometry.pose_at(s);
  const Pose2D T_s_odom = inverse(pose_s.value_or(Pose2D{}));
  grid_.clear();
  const std::size_t sensors = next_slot_.size();
  for (std::size_t i = 0; i < sensors; ++i) {
    // Every sensor's newest aggregate_scans batches taken at or before s. (Only the newest one of
    // the sensors not updating was tried: a static object seen by two sensors then changed its
    // shape from one update to the next, the shape aligner took that for motion, and static
    // objects were classified moving: walk_around, table_stop in the simulator's evaluation.)
    const double window_ns = params_.aggregate_window_s * 1e9;
    const auto keep = static_cast<std::size_t>(params_.aggregate_scans);
    const auto eligible = [&](const HeldBatch& h) {
      return h.valid && !h.pending && h.stamp_ns <= s && s - h.stamp_ns <= max_age_ns;
    };
    // The window counts from the sensor's own newest batch, not from s: the batches a sensor
    // contributes then stay the same between its updates and the other sensors' (a shape that
    // changed with whose update it was looked like motion to the shape aligner).
    MonoTimeNs newest_ns = 0;
    bool any = false;
    for (std::size_t j = 0; j < slots_; ++j) {
      const HeldBatch& held = held_[i * slots_ + j];
      if (!eligible(held)) continue;
      newest_ns = any ? std::max(newest_ns, held.stamp_ns) : held.stamp_ns;
      any = true;
    }
    for (std::size_t j = 0; j < slots_; ++j) {
      const HeldBatch& held = held_[i * slots_ + j];
      if (!eligible(held)) continue;
      std::size_t newer = 0;  // eligible batches of this sensor newer than this one
      for (std::size_t m = 0; m < slots_; ++m) {
        const HeldBatch& o = held_[i * slots_ + m];
        if (m != j && eligible(o) &&
            (o.stamp_ns > held.stamp_ns || (o.stamp_ns == held.stamp_ns && m < j))) {
          ++newer;
        }
      }
      if (newer >= keep) continue;
      if (newer > 0 && static_cast<double>(newest_ns - held.stamp_ns) > window_ns) continue;
      std::span<const ObstaclePoint> points = held.points;
      if (held.stamp_ns != s && pose_s) {
        // Into the base frame at s: T_s_b = T_odom_s^-1 T_odom_b.
        const Pose2D T = compose(T_s_odom, odometry.pose_at(held.stamp_ns).value_or(*pose_s));
        if (!is_identity(T)) {
          const double c = std::cos(T.yaw_rad);
          const double sn = std::sin(T.yaw_rad);
          scratch_.clear();
          for (const ObstaclePoint& p : held.points) {
            scratch_.push_back({static_cast<float>(T.x_m + c * p.x_m - sn * p.y_m),
                                static_cast<float>(T.y_m + sn * p.x_m + c * p.y_m), p.z_m});
          }
          points = scratch_;
        }
      }
      grid_.insert(static_cast<std::uint16_t>(i), points);
      fused_mask_ |= 1U << i;
      stats_.points += static_cast<std::uint32_t>(points.size());
    }
  }
}

void FusionCycle::update_at(MonoTimeNs s, const PoseHistory& odometry) {
  build_grid(s, odometry);
  clustering_.run(grid_);
  // The base motion between the two updates' acquisition times.
  const std::optional<Pose2D> pose = odometry.pose_at(s);
  const Pose2D motion = have_update_ && last_update_pose_known_ && pose
                            ? relative_motion(last_update_pose_, *pose)
                            : Pose2D{};
  tracker_.update(clustering_, s, motion, &grid_);
  have_update_ = true;
  last_update_ns_ = s;
  last_update_pose_ = pose.value_or(Pose2D{});
  last_update_pose_known_ = pose.has_value();
  ++stats_.updates;
  ++stats_.total_updates;
}

void FusionCycle::predict_output(const PoseHistory& odometry) {
  output_tracks_.clear();
  output_cells_.clear();
  output_centres_.clear();
  // Robot motion from the last update to the output stamp.
  Pose2D motion;
  if (last_update_pose_known_) {
    if (const std::optional<Pose2D> pose = odometry.pose_at(output_stamp_ns_)) {
      motion = relative_motion(last_update_pose_, *pose);
    }
  }
  const double dt = 1e-9 * static_cast<double>(output_stamp_ns_ - last_update_ns_);
  const double c = std::cos(motion.yaw_rad);
  const double s = std::sin(motion.yaw_rad);
  // A point p of the update's frame in the output frame: R^T (p - t).
  const auto to_output = [&](double x, double y) {
    const double dx = x - motion.x_m;
    const double dy = y - motion.y_m;
    return Eigen::Vector2d(c * dx + s * dy, -s * dx + c * dy);
  };
  const auto max_age_ns = static_cast<MonoTimeNs>(params_.max_batch_age_s * 1e9);
  if (have_update_ && output_stamp_ns_ - last_update_ns_ <= max_age_ns) {
    for (const Eigen::Vector2d& p : grid_.occupied_discs().centres) {
      output_centres_.push_back(to_output(p.x(), p.y()));
    }
  }
  const GridGeometry geometry = GridGeometry::of(params_.grid);
  const auto coast_max_ns = static_cast<MonoTimeNs>(params_.tracking.coast_max_s * 1e9);
  const auto tracks = tracker_.tracks();
  for (std::size_t i = 0; i < tracks.size(); ++i) {
    const Track& t = tracks[i];
    if (output_stamp_ns_ - t.last_seen_ns > coast_max_ns) continue;
    CvState kf = tracker_.filter_state(i);
    if (dt > 0.0 && cv_is_finite(kf)) {
      const double q = params_.tracking.filter.accel_psd_m2ps3;
      const CvState before = kf;
      const KalmanStatus st = tracker_.predicts_on_velocity(t, kf) ? cv_predict(kf, dt, q)
                                                                   : cv_predict_standing(kf, dt, q);
      if (st != KalmanStatus::kOk) kf = before;  // the update's state, unpredicted
    }
    const Eigen::Vector2d displacement(kf.x(0) - t.x_m, kf.x(1) - t.y_m);  // update frame
    if (!is_identity(motion)) cv_ego_motion(kf, motion);
    Track o = t;
    o.x_m = kf.x(0);
    o.y_m = kf.x(1);
    o.vx_mps = kf.x(2);
    o.vy_mps = kf.x(3);
    for (int r = 0; r < 4; ++r) {
      for (int k = 0; k < 4; ++k) o.covariance[static_cast<std::size_t>(4 * r + k)] = kf.P(r, k);
    }
    // The footprint moved with the track and into the output frame.
    o.footprint_first = static_cast<std::uint32_t>(output_cells_.size());
    for (const GridCell& cell : tracker_.footprint(t)) {
      if (output_cells_.size() >= output_cells_.capacity()) break;
      const Eigen::Vector2d p = to_output(geometry.center_x(cell.ix) + displacement.x(),
                                          geometry.center_y(cell.iy) + displacement.y());
      GridCell g;
      if (geometry.cell_at(p.x(), p.y(), g)) output_cells_.push_back(g);
    }
    o.footprint_count = static_cast<std::uint32_t>(output_cells_.size()) - o.footprint_first;
    output_tracks_.push_back(o);
  }
}

}  // namespace safetrack
