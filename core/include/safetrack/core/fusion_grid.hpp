#pragma once
// Robot-centred 2D fusion grid with per-cell features (points per sensor, height band).
// Origin at the robot base, x forward, y left; cell (0,0) is the corner at (-size/2, -size/2).
#include <Eigen/Core>
#include <cstdint>
#include <span>
#include <vector>

#include "safetrack/core/param_archive.hpp"
#include "safetrack/core/types.hpp"

namespace safetrack {

struct GridParams {
  double size_m{16.0};           ///< side length of the square grid [m]
  double resolution_m{0.1};      ///< cell side [m]
  double floor_height_m{0.05};   ///< points at or below are floor [m]
  double ceiling_height_m{2.0};  ///< points at or above are ceiling [m]

  template <typename Archive>
  void serialize(Archive& a) {
    a("size_m", size_m, Bounds{1.0, 200.0}, "side length of the square robot-centred grid [m]");
    a("resolution_m", resolution_m, Bounds{0.01, 1.0}, "cell side length [m]");
    a("floor_height_m", floor_height_m, Bounds{-1.0, 1.0},
      "points at or below this height above ground are floor [m]");
    a("ceiling_height_m", ceiling_height_m, Bounds{0.1, 10.0},
      "points at or above this height are ceiling [m]");
  }
};

/// Features of one occupied cell.
struct CellFeatures {
  std::array<std::uint16_t, kMaxSensors> points_per_sensor{};
  std::uint16_t total_points{0};
  float min_z_m{0.0F};
  float max_z_m{0.0F};
};

/// The occupied cells of one cycle as discs for the safety decision's raw-occupancy backstop:
/// each cell's centre in the robot frame, each disc of radius_m covering its square cell (half
/// the diagonal), so every point that fell into the cell lies within its disc.
struct OccupiedCellDiscs {
  std::span<const Eigen::Vector2d> centres;
  double radius_m{0.0};
};

/// Counts of what a grid rejected, for health output.
struct GridCounters {
  std::uint64_t accepted{0};
  std::uint64_t outside_grid{0};
  std::uint64_t outside_height_band{0};
  std::uint64_t not_finite{0};
};

class FusionGrid {
 public:
  /// @note Allocates once, here; clear() and insert() never allocate.
  explicit FusionGrid(const GridParams& params);

  /// Forgets all points; costs O(occupied cells), not O(grid cells).
  void clear();
  /// Adds the points of one sensor. Non-finite and out-of-band points are counted and dropped.
  void insert(std::uint16_t sensor_index, std::span<const ObstaclePoint> points);

  int cells_per_side() const { return cells_per_side_; }
  double resolution_m() const { return params_.resolution_m; }
  bool occupied(int ix, int iy) const { return cell_of_[index(ix, iy)] >= 0; }
  const CellFeatures* features(int ix, int iy) const;
  /// Slot of a cell in occupied_cells()/features_at_slot(), or -1 if free or outside the grid.
  std::int32_t slot_of(int ix, int iy) const {
    if (ix < 0 || iy < 0 || ix >= cells_per_side_ || iy >= cells_per_side_) return -1;
    return cell_of_[index(ix, iy)];
  }
  /// Occupied cells in insertion order, as linear indices iy * cells_per_side + ix.
  std::span<const std::int32_t> occupied_cells() const { return occupied_; }
  const CellFeatures& features_at_slot(std::size_t slot) const { return features_[slot]; }
  /// Centres of the occupied cells in occupied_cells() order, kept by insert() (no work here,
  /// nothing allocated per cycle); valid until the next clear() or insert().
  OccupiedCellDiscs occupied_discs() const { return {centres_, cell_disc_radius_m_}; }
  /// Centre of a cell in the robot frame.
  double cell_center_x(int ix) const { return origin_m_ + (ix + 0.5) * params_.resolution_m; }
  double cell_center_y(int iy) const { return origin_m_ + (iy + 0.5) * params_.resolution_m; }
  const GridCounters& counters() const { return counters_; }

 private:
  std::size_t index(int ix, int iy) const {
    return static_cast<std::size_t>(iy) * static_cast<std::size_t>(cells_per_side_) +
           static_cast<std::size_t>(ix);
  }

  GridParams params_;
  int cells_per_side_{0};
  double origin_m_{0.0};
  double cell_disc_radius_m_{0.0};
  std::vector<std::int32_t> cell_of_;     ///< per grid cell: slot in features_, or -1
  std::vector<std::int32_t> occupied_;    ///< linear indices of occupied cells
  std::vector<CellFeatures> features_;    ///< per occupied cell, same order as occupied_
  std::vector<Eigen::Vector2d> centres_;  ///< per occupied cell, same order as occupied_
  GridCounters counters_;
};

}  // namespace safetrack
