#include "safetrack/core/clustering.hpp"

#include <gtest/gtest.h>

#include <vector>

namespace safetrack {
namespace {

GridParams grid_params() {
  GridParams p;
  p.size_m = 4.0;
  p.resolution_m = 0.1;  // 40 x 40, origin (-2, -2)
  return p;
}

/// A point at the centre of cell (ix, iy) of a 0.1 m grid with origin (-2, -2).
ObstaclePoint at_cell(int ix, int iy) {
  return {static_cast<float>(-2.0 + 0.1 * ix + 0.05), static_cast<float>(-2.0 + 0.1 * iy + 0.05),
          0.5F};
}

// Diagonal neighbours belong to one cluster (8-adjacency), a one-cell gap separates clusters.
TEST(Clustering, DiagonalCellsJoinAndGapsSeparate) {
  FusionGrid grid(grid_params());
  const std::vector<ObstaclePoint> pts{at_cell(10, 10), at_cell(11, 11), at_cell(12, 12),
                                       at_cell(14, 12)};
  grid.insert(0, pts);
  Clustering clustering(ClusteringParams{}, grid.cells_per_side());
  clustering.run(grid);
  ASSERT_EQ(clustering.clusters().size(), 2U);
  std::vector<std::uint32_t> sizes;
  for (const Cluster& c : clustering.clusters()) sizes.push_back(c.cell_count);
  std::sort(sizes.begin(), sizes.end());
  EXPECT_EQ(sizes, (std::vector<std::uint32_t>{1, 3}));
}

// The cluster's features are the union of its cells': centroid, heights, per-sensor points.
TEST(Clustering, ClusterFeaturesSummariseItsCells) {
  FusionGrid grid(grid_params());
  std::vector<ObstaclePoint> a{at_cell(20, 20), at_cell(21, 20)};
  a[1].z_m = 1.5F;
  const std::vector<ObstaclePoint> b{at_cell(21, 20)};
  grid.insert(0, a);
  grid.insert(3, b);
  Clustering clustering(ClusteringParams{}, grid.cells_per_side());
  clustering.run(grid);
  ASSERT_EQ(clustering.clusters().size(), 1U);
  const Cluster& c = clustering.clusters()[0];
  EXPECT_EQ(c.cell_count, 2U);
  EXPECT_NEAR(c.centroid_x_m, 0.1, 1e-9);  // mean of cell centres 0.05 and 0.15
  EXPECT_NEAR(c.centroid_y_m, 0.05, 1e-9);
  EXPECT_FLOAT_EQ(c.min_z_m, 0.5F);
  EXPECT_FLOAT_EQ(c.max_z_m, 1.5F);
  EXPECT_EQ(c.points_per_sensor[0], 2U);
  EXPECT_EQ(c.points_per_sensor[3], 1U);
  EXPECT_EQ(c.sensor_mask, (1U << 0) | (1U << 3));
  EXPECT_EQ(clustering.cells_of(c).size(), 2U);
}

// A long wall is one cluster, never dropped for its size.
TEST(Clustering, LargeClusterIsKept) {
  FusionGrid grid(grid_params());
  std::vector<ObstaclePoint> wall;
  for (int ix = 0; ix < 40; ++ix) wall.push_back(at_cell(ix, 5));
  grid.insert(0, wall);
  Clustering clustering(ClusteringParams{}, grid.cells_per_side());
  clustering.run(grid);
  ASSERT_EQ(clustering.clusters().size(), 1U);
  EXPECT_EQ(clustering.clusters()[0].cell_count, 40U);
}

// More components than max_clusters: the rest are counted as overflow, and small ones as noise.
TEST(Clustering, BoundsTheClusterCountAndCountsOverflow) {
  FusionGrid grid(grid_params());
  std::vector<ObstaclePoint> pts;
  for (int i = 0; i < 10; ++i) {
    pts.push_back(at_cell(2 + 3 * i, 2));
    pts.push_back(at_cell(2 + 3 * i, 3));
  }
  pts.push_back(at_cell(30, 30));  // a single cell: noise with min_cells = 2
  grid.insert(0, pts);
  ClusteringParams params;
  params.max_clusters = 4;
  params.min_cells = 2;
  Clustering clustering(params, grid.cells_per_side());
  clustering.run(grid);
  EXPECT_EQ(clustering.clusters().size(), 4U);
  EXPECT_EQ(clustering.counters().overflow, 6U);
  EXPECT_EQ(clustering.counters().too_small, 1U);
}

}  // namespace
}  // namespace safetrack
