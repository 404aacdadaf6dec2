#include "safetrack/core/fusion_grid.hpp"

#include <algorithm>
#include <cmath>

namespace safetrack {

FusionGrid::FusionGrid(const GridParams& params)
    : params_(params),
      cells_per_side_(static_cast<int>(std::ceil(params.size_m / params.resolution_m))),
      origin_m_(-0.5 * cells_per_side_ * params.resolution_m),
      cell_disc_radius_m_(0.5 * std::sqrt(2.0) * params.resolution_m) {
  const auto total = static_cast<std::size_t>(cells_per_side_) * cells_per_side_;
  cell_of_.assign(total, -1);
  occupied_.reserve(total);
  features_.reserve(total);
  centres_.reserve(total);
}

void FusionGrid::clear() {
  for (const std::int32_t cell : occupied_) cell_of_[static_cast<std::size_t>(cell)] = -1;
  occupied_.clear();
  features_.clear();
  centres_.clear();
}

void FusionGrid::insert(std::uint16_t sensor_index, std::span<const ObstaclePoint> points) {
  const double inv_res = 1.0 / params_.resolution_m;
  const std::size_t sensor = std::min<std::size_t>(sensor_index, kMaxSensors - 1);
  for (const ObstaclePoint& p : points) {
    if (!std::isfinite(p.x_m) || !std::isfinite(p.y_m) || !std::isfinite(p.z_m)) {
      ++counters_.not_finite;
      continue;
    }
    if (p.z_m <= params_.floor_height_m || p.z_m >= params_.ceiling_height_m) {
      ++counters_.outside_height_band;
      continue;
    }
    const double fx = (p.x_m - origin_m_) * inv_res;
    const double fy = (p.y_m - origin_m_) * inv_res;
    if (fx < 0.0 || fy < 0.0 || fx >= cells_per_side_ || fy >= cells_per_side_) {
      ++counters_.outside_grid;
      continue;
    }
    const auto linear = index(static_cast<int>(fx), static_cast<int>(fy));
    std::int32_t slot = cell_of_[linear];
    if (slot < 0) {
      slot = static_cast<std::int32_t>(features_.size());
      cell_of_[linear] = slot;
      occupied_.push_back(static_cast<std::int32_t>(linear));  // within reserved capacity
      features_.push_back(CellFeatures{});
      centres_.emplace_back(cell_center_x(static_cast<int>(fx)),
                            cell_center_y(static_cast<int>(fy)));
      features_.back().min_z_m = p.z_m;
      features_.back().max_z_m = p.z_m;
    }
    CellFeatures& cell = features_[static_cast<std::size_t>(slot)];
    if (cell.points_per_sensor[sensor] < UINT16_MAX) ++cell.points_per_sensor[sensor];
    if (cell.total_points < UINT16_MAX) ++cell.total_points;
    cell.min_z_m = std::min(cell.min_z_m, p.z_m);
    cell.max_z_m = std::max(cell.max_z_m, p.z_m);
    ++counters_.accepted;
  }
}

const CellFeatures* FusionGrid::features(int ix, int iy) const {
  if (ix < 0 || iy < 0 || ix >= cells_per_side_ || iy >= cells_per_side_) return nullptr;
  const std::int32_t slot = cell_of_[index(ix, iy)];
  return slot < 0 ? nullptr : &features_[static_cast<std::size_t>(slot)];
}

}  // namespace safetrack
