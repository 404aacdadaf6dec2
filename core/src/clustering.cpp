#include "safetrack/core/clustering.hpp"

#include <algorithm>

namespace safetrack {

Clustering::Clustering(const ClusteringParams& params, int cells_per_side)
    : params_(params), cells_per_side_(cells_per_side) {
  const auto total = static_cast<std::size_t>(cells_per_side) * cells_per_side;
  visited_.reserve(total);
  stack_.reserve(total);
  cells_.reserve(total);
  clusters_.reserve(static_cast<std::size_t>(params.max_clusters));
}

void Clustering::run(const FusionGrid& grid) {
  const auto occupied = grid.occupied_cells();
  visited_.assign(occupied.size(), 0);  // within reserved capacity: no allocation
  cells_.clear();
  clusters_.clear();
  const int side = cells_per_side_;

  for (std::size_t seed = 0; seed < occupied.size(); ++seed) {
    if (visited_[seed]) continue;
    visited_[seed] = 1;
    stack_.clear();
    stack_.push_back(static_cast<std::int32_t>(seed));

    Cluster cluster;
    cluster.first_cell = static_cast<std::uint32_t>(cells_.size());
    cluster.min_z_m = grid.features_at_slot(seed).min_z_m;
    cluster.max_z_m = grid.features_at_slot(seed).max_z_m;
    double sum_x = 0.0;
    double sum_y = 0.0;

    while (!stack_.empty()) {
      const auto slot = static_cast<std::size_t>(stack_.back());
      stack_.pop_back();
      const int linear = occupied[slot];
      const int ix = linear % side;
      const int iy = linear / side;
      cells_.push_back(GridCell{static_cast<std::int16_t>(ix), static_cast<std::int16_t>(iy)});
      sum_x += grid.cell_center_x(ix);
      sum_y += grid.cell_center_y(iy);

      const CellFeatures& f = grid.features_at_slot(slot);
      cluster.min_z_m = std::min(cluster.min_z_m, f.min_z_m);
      cluster.max_z_m = std::max(cluster.max_z_m, f.max_z_m);
      cluster.total_points += f.total_points;
      for (std::size_t s = 0; s < kMaxSensors; ++s) {
        cluster.points_per_sensor[s] += f.points_per_sensor[s];
        if (f.points_per_sensor[s] > 0) cluster.sensor_mask |= 1U << s;
      }

      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          if (dx == 0 && dy == 0) continue;
          const std::int32_t next = grid.slot_of(ix + dx, iy + dy);
          if (next < 0 || visited_[static_cast<std::size_t>(next)]) continue;
          visited_[static_cast<std::size_t>(next)] = 1;
          stack_.push_back(next);
        }
      }
    }

    cluster.cell_count = static_cast<std::uint32_t>(cells_.size()) - cluster.first_cell;
    if (cluster.cell_count < static_cast<std::uint32_t>(params_.min_cells)) {
      ++counters_.too_small;
      cells_.resize(cluster.first_cell);
      continue;
    }
    if (clusters_.size() >= static_cast<std::size_t>(params_.max_clusters)) {
      ++counters_.overflow;
      cells_.resize(cluster.first_cell);
      continue;
    }
    cluster.centroid_x_m = sum_x / cluster.cell_count;
    cluster.centroid_y_m = sum_y / cluster.cell_count;
    clusters_.push_back(cluster);
  }
}

}  // namespace safetrack
