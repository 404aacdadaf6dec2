#include "safetrack/core/fusion_grid.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

namespace safetrack {
namespace {

GridParams small_grid() {
  GridParams p;
  p.size_m = 4.0;
  p.resolution_m = 0.5;  // 8 x 8 cells, origin at (-2, -2)
  p.floor_height_m = 0.05;
  p.ceiling_height_m = 2.0;
  return p;
}

// A point lands in the cell that contains it, counted for its sensor.
TEST(FusionGrid, PointFallsIntoItsCellWithSensorCount) {
  FusionGrid grid(small_grid());
  const std::vector<ObstaclePoint> pts{{0.1F, 0.1F, 0.3F}, {0.2F, 0.3F, 1.2F}, {-1.9F, 1.9F, 0.5F}};
  grid.insert(2, pts);
  ASSERT_EQ(grid.cells_per_side(), 8);
  const CellFeatures* c = grid.features(4, 4);  // (0..0.5, 0..0.5)
  ASSERT_NE(c, nullptr);
  EXPECT_EQ(c->points_per_sensor[2], 2);
  EXPECT_EQ(c->total_points, 2);
  EXPECT_FLOAT_EQ(c->min_z_m, 0.3F);
  EXPECT_FLOAT_EQ(c->max_z_m, 1.2F);
  EXPECT_TRUE(grid.occupied(0, 7));
  EXPECT_FALSE(grid.occupied(3, 3));
  EXPECT_EQ(grid.occupied_cells().size(), 2U);
  EXPECT_DOUBLE_EQ(grid.cell_center_x(4), 0.25);
}

// Floor, ceiling, outside and non-finite points never count, but are counted as rejected.
TEST(FusionGrid, RejectsAndCountsPointsOutsideBandGridOrNotFinite) {
  FusionGrid grid(small_grid());
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  const std::vector<ObstaclePoint> pts{{0.1F, 0.1F, 0.01F}, {0.1F, 0.1F, 2.5F}, {5.0F, 0.0F, 0.5F},
                                       {nan, 0.0F, 0.5F},   {0.0F, inf, 0.5F},  {0.0F, 0.0F, 0.5F}};
  grid.insert(0, pts);
  EXPECT_EQ(grid.counters().outside_height_band, 2U);
  EXPECT_EQ(grid.counters().outside_grid, 1U);
  EXPECT_EQ(grid.counters().not_finite, 2U);
  EXPECT_EQ(grid.counters().accepted, 1U);
  EXPECT_EQ(grid.occupied_cells().size(), 1U);
}

// clear() forgets every occupied cell so the next cycle starts empty.
TEST(FusionGrid, ClearEmptiesTheGrid) {
  FusionGrid grid(small_grid());
  const std::vector<ObstaclePoint> pts{{0.1F, 0.1F, 0.3F}, {1.1F, -1.1F, 0.3F}};
  grid.insert(0, pts);
  grid.clear();
  EXPECT_TRUE(grid.occupied_cells().empty());
  EXPECT_FALSE(grid.occupied(4, 4));
  EXPECT_EQ(grid.features(4, 4), nullptr);
}

// The occupied cells as discs for the decision's backstop: one centre per occupied cell, in
// occupied_cells() order, each disc covering its square cell; clear() empties them, and the
// storage is the grid's own (the same buffer from cycle to cycle: nothing allocated).
TEST(FusionGrid, OccupiedDiscsCoverEveryOccupiedCell) {
  FusionGrid grid(small_grid());
  const std::vector<ObstaclePoint> pts{{0.1F, 0.1F, 0.3F}, {0.4F, 0.2F, 0.3F}, {1.1F, -1.9F, 0.3F}};
  grid.insert(0, pts);
  const OccupiedCellDiscs discs = grid.occupied_discs();
  ASSERT_EQ(discs.centres.size(), grid.occupied_cells().size());
  ASSERT_EQ(discs.centres.size(), 2U);
  EXPECT_DOUBLE_EQ(discs.radius_m, 0.5 * std::sqrt(2.0) * 0.5);
  for (std::size_t i = 0; i < discs.centres.size(); ++i) {
    const int linear = grid.occupied_cells()[i];
    EXPECT_DOUBLE_EQ(discs.centres[i].x(), grid.cell_center_x(linear % grid.cells_per_side()));
    EXPECT_DOUBLE_EQ(discs.centres[i].y(), grid.cell_center_y(linear / grid.cells_per_side()));
  }
  for (const ObstaclePoint& p : pts) {
    bool covered = false;
    for (const Eigen::Vector2d& c : discs.centres) {
      covered = covered || std::hypot(p.x_m - c.x(), p.y_m - c.y()) <= discs.radius_m;
    }
    EXPECT_TRUE(covered) << p.x_m << " " << p.y_m;
  }
  const Eigen::Vector2d* storage = discs.centres.data();
  grid.clear();
  EXPECT_TRUE(grid.occupied_discs().centres.empty());
  grid.insert(1, pts);
  EXPECT_EQ(grid.occupied_discs().centres.data(), storage);
}

// Two sensors seeing the same cell keep separate counts.
TEST(FusionGrid, KeepsPointCountsPerSensor) {
  FusionGrid grid(small_grid());
  const std::vector<ObstaclePoint> a{{0.1F, 0.1F, 0.3F}};
  const std::vector<ObstaclePoint> b{{0.2F, 0.2F, 0.4F}, {0.3F, 0.3F, 0.4F}};
  grid.insert(0, a);
  grid.insert(1, b);
  const CellFeatures* c = grid.features(4, 4);
  ASSERT_NE(c, nullptr);
  EXPECT_EQ(c->points_per_sensor[0], 1);
  EXPECT_EQ(c->points_per_sensor[1], 2);
}

}  // namespace
}  // namespace safetrack
