#include "safetrack/core/fusion_cycle.hpp"

namespace safetrack {

FusionCycle::FusionCycle(const FusionParams& params)
    : grid_(params.grid),
      clustering_(params.clustering, grid_.cells_per_side()),
      tracker_(params.tracking, params.clustering.max_clusters,
               grid_.cells_per_side() * grid_.cells_per_side()) {}

void FusionCycle::begin() {
  grid_.clear();
  stats_.batches = 0;
  stats_.points = 0;
}

void FusionCycle::add_batch(const BatchHeader& header, std::span<const ObstaclePoint> points) {
  grid_.insert(header.sensor_index, points);
  ++stats_.batches;
  stats_.points += static_cast<std::uint32_t>(points.size());
}

void FusionCycle::finish(MonoTimeNs stamp_ns, const Pose2D& T_prev_curr) {
  clustering_.run(grid_);
  tracker_.update(clustering_, stamp_ns, T_prev_curr);
  ++stats_.cycle;
  stats_.clusters = static_cast<std::uint32_t>(clustering_.clusters().size());
  stats_.tracks = static_cast<std::uint32_t>(tracker_.tracks().size());
}

}  // namespace safetrack
