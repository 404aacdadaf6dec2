#pragma once
// 8-connected components of the occupied cells of a FusionGrid. Each component becomes a Cluster
// with its features and its cell list (the 2D shape). Clusters are never dropped for their size (a
// wall is an obstacle too); only the count is bounded, and overflow is counted.
#include <cstdint>
#include <span>
#include <vector>

#include "safetrack/core/fusion_grid.hpp"

namespace safetrack {

struct ClusteringParams {
  int min_cells{1};        ///< smaller components are noise [cells]
  int max_clusters{2048};  ///< clusters beyond this are counted as overflow

  template <typename Archive>
  void serialize(Archive& a) {
    a("min_cells", min_cells, Bounds{1, 1000}, "components with fewer cells are noise [cells]");
    a("max_clusters", max_clusters, Bounds{1, 65535},
      "most clusters kept per cycle; more are counted as overflow");
  }
};

struct GridCell {
  std::int16_t ix{0};
  std::int16_t iy{0};
};

struct Cluster {
  std::uint32_t first_cell{0};  ///< into Clustering::cells()
  std::uint32_t cell_count{0};
  double centroid_x_m{0.0};  ///< mean of the cell centres (shape centroid) [m]
  double centroid_y_m{0.0};
  float min_z_m{0.0F};
  float max_z_m{0.0F};
  std::uint32_t total_points{0};
  std::array<std::uint32_t, kMaxSensors> points_per_sensor{};
  std::uint32_t sensor_mask{0};  ///< bit i: sensor i saw this cluster
};

struct ClusteringCounters {
  std::uint64_t overflow{0};   ///< components beyond max_clusters
  std::uint64_t too_small{0};  ///< components under min_cells
};

class Clustering {
 public:
  /// @note Allocates once for a grid of `cells_per_side`; run() never allocates.
  Clustering(const ClusteringParams& params, int cells_per_side);

  /// Labels the grid's occupied cells; results valid until the next run().
  void run(const FusionGrid& grid);

  std::span<const Cluster> clusters() const { return clusters_; }
  std::span<const GridCell> cells() const { return cells_; }
  std::span<const GridCell> cells_of(const Cluster& c) const {
    return std::span<const GridCell>(cells_).subspan(c.first_cell, c.cell_count);
  }
  const ClusteringCounters& counters() const { return counters_; }

 private:
  ClusteringParams params_;
  int cells_per_side_;
  std::vector<std::uint8_t> visited_;  ///< per occupied-cell slot of the grid
  std::vector<std::int32_t> stack_;
  std::vector<GridCell> cells_;
  std::vector<Cluster> clusters_;
  ClusteringCounters counters_;
};

}  // namespace safetrack
