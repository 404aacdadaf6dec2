#include "safetrack/core/fusion_cycle.hpp"

#include <algorithm>
#include <cmath>

namespace safetrack {

FusionCycle::FusionCycle(const FusionParams& params,
                         std::span<const std::size_t> max_points_per_sensor)
    : params_(params),
      grid_(params.grid),
      clustering_(params.clustering, grid_.cells_per_side()),
      tracker_(params.tracking, params.clustering.max_clusters,
               grid_.cells_per_side() * grid_.cells_per_side(), params.grid),
      aligner_(params.alignment) {
  params_.aggregate_scans = std::max(params_.aggregate_scans, 1);
  const auto k = static_cast<std::size_t>(params_.aggregate_scans);
  const std::size_t sensors = std::min(max_points_per_sensor.size(), kMaxSensors);
  std::size_t largest = 0;
  held_.resize(sensors * k);
  next_slot_.assign(sensors, 0);
  for (std::size_t i = 0; i < sensors; ++i) {
    for (std::size_t j = 0; j < k; ++j) held_[i * k + j].points.reserve(max_points_per_sensor[i]);
    largest = std::max(largest, max_points_per_sensor[i]);
  }
  scratch_.reserve(largest);
  if (params_.alignment.enabled) tracker_.set_shape_aligner(&aligner_);
}

void FusionCycle::begin() {
  stats_.batches = 0;
  stats_.points = 0;
}

void FusionCycle::add_batch(const BatchHeader& header, std::span<const ObstaclePoint> points) {
  ++stats_.batches;
  if (header.sensor_index >= next_slot_.size()) {
    ++stats_.unknown_sensor;
    return;
  }
  const auto k = static_cast<std::uint32_t>(params_.aggregate_scans);
  std::uint32_t& slot = next_slot_[header.sensor_index];
  HeldBatch& held = held_[header.sensor_index * k + slot];
  slot = (slot + 1) % k;
  const std::size_t n = std::min(points.size(), held.points.capacity());
  stats_.truncated_points += points.size() - n;
  held.points.assign(points.begin(), points.begin() + static_cast<std::ptrdiff_t>(n));
  held.stamp_ns = header.stamp_ns;
  held.T_curr_batch = Pose2D{};
  held.valid = true;
}

void FusionCycle::finish(MonoTimeNs stamp_ns, const Pose2D& T_prev_curr) {
  const Pose2D T_curr_prev = inverse(T_prev_curr);
  const bool robot_moved =
      T_prev_curr.x_m != 0.0 || T_prev_curr.y_m != 0.0 || T_prev_curr.yaw_rad != 0.0;
  const auto max_age_ns = static_cast<MonoTimeNs>(params_.max_batch_age_s * 1e9);
  grid_.clear();
  fused_mask_ = 0;
  const auto k = static_cast<std::size_t>(params_.aggregate_scans);
  for (std::size_t b = 0; b < held_.size(); ++b) {
    HeldBatch& held = held_[b];
    const std::size_t i = b / k;  // sensor
    if (!held.valid) continue;
    if (stamp_ns - held.stamp_ns > max_age_ns) {
      held.valid = false;  // too old to describe the present
      continue;
    }
    if (robot_moved) held.T_curr_batch = compose(T_curr_prev, held.T_curr_batch);
    std::span<const ObstaclePoint> points = held.points;
    const Pose2D& T = held.T_curr_batch;
    if (T.x_m != 0.0 || T.y_m != 0.0 || T.yaw_rad != 0.0) {
      const double c = std::cos(T.yaw_rad);
      const double s = std::sin(T.yaw_rad);
      scratch_.clear();
      for (const ObstaclePoint& p : held.points) {
        scratch_.push_back({static_cast<float>(T.x_m + c * p.x_m - s * p.y_m),
                            static_cast<float>(T.y_m + s * p.x_m + c * p.y_m), p.z_m});
      }
      points = scratch_;
    }
    grid_.insert(static_cast<std::uint16_t>(i), points);
    fused_mask_ |= 1U << i;
    stats_.points += static_cast<std::uint32_t>(points.size());
  }
  clustering_.run(grid_);
  tracker_.update(clustering_, stamp_ns, T_prev_curr, &grid_);
  ++stats_.cycle;
  stats_.clusters = static_cast<std::uint32_t>(clustering_.clusters().size());
  stats_.tracks = static_cast<std::uint32_t>(tracker_.tracks().size());
}

}  // namespace safetrack
