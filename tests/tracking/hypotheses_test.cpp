#include "safetrack/core/hypotheses.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <set>
#include <utility>
#include <vector>

namespace safetrack {
namespace {

/// A 10 m grid at 0.1 m: 100 cells per side, cell (50, 50) has its corner at the robot.
GridParams small_grid() {
  GridParams p;
  p.size_m = 10.0;
  p.resolution_m = 0.1;
  return p;
}

struct Box {
  int ix0, iy0, ix1, iy1;  ///< inclusive cell range
};

std::vector<GridCell> cells_of(std::initializer_list<Box> boxes) {
  std::vector<GridCell> out;
  for (const Box& b : boxes) {
    for (int iy = b.iy0; iy <= b.iy1; ++iy) {
      for (int ix = b.ix0; ix <= b.ix1; ++ix) {
        out.push_back({static_cast<std::int16_t>(ix), static_cast<std::int16_t>(iy)});
      }
    }
  }
  return out;
}

class HypothesesFixture : public ::testing::Test {
 protected:
  HypothesesFixture()
      : geometry_(GridGeometry::of(small_grid())),
        grid_(small_grid()),
        clustering_(ClusteringParams{}, grid_.cells_per_side()) {}

  /// Fills the grid with one point per cell of `boxes` for sensor 0, plus `extra_points`
  /// points per cell for sensor 1 in the boxes of `sensor1`.
  void fill(std::initializer_list<Box> boxes, std::initializer_list<Box> sensor1 = {}) {
    grid_.clear();
    std::vector<ObstaclePoint> pts;
    for (const GridCell& c : cells_of(boxes)) {
      pts.push_back({static_cast<float>(geometry_.center_x(c.ix)),
                     static_cast<float>(geometry_.center_y(c.iy)), 0.3F});
    }
    grid_.insert(0, pts);
    pts.clear();
    for (const GridCell& c : cells_of(sensor1)) {
      for (int k = 0; k < 3; ++k) {
        pts.push_back({static_cast<float>(geometry_.center_x(c.ix)),
                       static_cast<float>(geometry_.center_y(c.iy)), 1.2F});
      }
    }
    grid_.insert(1, pts);
    clustering_.run(grid_);
  }

  std::vector<TrackShape> shapes(const std::vector<std::vector<GridCell>>& cells) const {
    std::vector<TrackShape> out;
    for (const auto& c : cells) {
      TrackShape s;
      s.cells = c;
      double x = 0.0;
      double y = 0.0;
      for (const GridCell& g : c) {
        x += geometry_.center_x(g.ix);
        y += geometry_.center_y(g.iy);
      }
      s.x_m = x / static_cast<double>(c.size());
      s.y_m = y / static_cast<double>(c.size());
      out.push_back(s);
    }
    return out;
  }

  static std::vector<const Hypothesis*> of_kind(const HypothesisGenerator& g, HypothesisKind k) {
    std::vector<const Hypothesis*> out;
    for (const Hypothesis& h : g.hypotheses()) {
      if (h.kind == k) out.push_back(&h);
    }
    return out;
  }

  GridGeometry geometry_;
  FusionGrid grid_;
  Clustering clustering_;
};

// Every cluster is a hypothesis, in clustering order, with the cluster's features and centroid.
TEST_F(HypothesesFixture, ClustersComeFirstInClusteringOrder) {
  fill({{10, 10, 11, 11}, {30, 30, 30, 32}, {70, 20, 75, 20}});
  HypothesisGenerator gen(HypothesisParams{}, geometry_, 512, 16, 20000);
  gen.generate(clustering_, {});
  ASSERT_EQ(clustering_.clusters().size(), 3U);
  ASSERT_EQ(gen.hypotheses().size(), 3U);
  EXPECT_EQ(gen.cluster_count(), 3U);
  for (std::uint32_t i = 0; i < 3; ++i) {
    const Hypothesis& h = gen.hypotheses()[i];
    const Cluster& c = clustering_.clusters()[i];
    EXPECT_EQ(h.kind, HypothesisKind::kCluster);
    EXPECT_EQ(h.member_count, 1);
    EXPECT_EQ(h.members[0], i);
    EXPECT_EQ(h.part, -1);
    EXPECT_EQ(h.cells.size(), c.cell_count);
    EXPECT_NEAR(h.position.x(), c.centroid_x_m, 1e-9);
    EXPECT_NEAR(h.position.y(), c.centroid_y_m, 1e-9);
    EXPECT_EQ(h.features.points_per_sensor[0], c.points_per_sensor[0]);
  }
  // A 6 x 1 line has spread only along x: var = (0.1^2) * (6^2 - 1) / 12.
  const Hypothesis& line = gen.hypotheses()[2];
  EXPECT_NEAR(line.spread(0, 0), 0.01 * 35.0 / 12.0, 1e-12);
  EXPECT_NEAR(line.spread(1, 1), 0.0, 1e-12);
}

// Two feet (two clusters 0.3 m apart) overlapping mostly one track (the person as one blob last
// cycle) give one composite hypothesis: their union, made for that track.
TEST_F(HypothesesFixture, CompositeJoinsTwoFeetOverlappingOneTrack) {
  fill({{50, 50, 51, 51}, {55, 50, 56, 51}});
  const std::vector<std::vector<GridCell>> tracks{cells_of({{50, 50, 56, 51}})};
  HypothesisGenerator gen(HypothesisParams{}, geometry_, 512, 16, 20000);
  gen.generate(clustering_, shapes(tracks));
  const auto composites = of_kind(gen, HypothesisKind::kComposite);
  ASSERT_EQ(composites.size(), 1U);
  const Hypothesis& h = *composites[0];
  EXPECT_EQ(h.member_count, 2);
  EXPECT_EQ(h.made_for_track, 0);
  EXPECT_EQ(h.cells.size(), 8U);
  EXPECT_EQ(h.features.cell_count, 8U);
  EXPECT_EQ(h.features.points_per_sensor[0], 8U);
  EXPECT_NEAR(h.position.x(), geometry_.center_x(53), 1e-9);  // midway between the feet
  EXPECT_NEAR(h.position.y(), geometry_.center_y(50) + 0.05, 1e-9);
  EXPECT_EQ(gen.hypotheses().size(), 3U);  // the clusters stay
  EXPECT_EQ(gen.counters().composites, 1U);
}

// Clusters that overlap mostly with different tracks are not joined.
TEST_F(HypothesesFixture, NoCompositeForClustersOfDifferentTracks) {
  fill({{50, 50, 51, 51}, {56, 50, 57, 51}});
  const std::vector<std::vector<GridCell>> tracks{cells_of({{50, 50, 51, 51}}),
                                                  cells_of({{56, 50, 57, 51}})};
  HypothesisParams p;
  p.composite_dilation_cells = 0;
  HypothesisGenerator gen(p, geometry_, 512, 16, 20000);
  gen.generate(clustering_, shapes(tracks));
  EXPECT_TRUE(of_kind(gen, HypothesisKind::kComposite).empty());
}

// With composite_dilation_cells, a foot two cells outside last cycle's shape still counts for
// the composite; without, it does not.
TEST_F(HypothesesFixture, CompositeCountsTheGrownShape) {
  fill({{50, 50, 51, 51}, {55, 50, 55, 51}});
  const std::vector<std::vector<GridCell>> tracks{cells_of({{50, 50, 53, 51}})};
  HypothesisParams p;
  p.composite_dilation_cells = 2;
  HypothesisGenerator grown(p, geometry_, 512, 16, 20000);
  grown.generate(clustering_, shapes(tracks));
  EXPECT_EQ(of_kind(grown, HypothesisKind::kComposite).size(), 1U);
  p.composite_dilation_cells = 0;
  HypothesisGenerator exact(p, geometry_, 512, 16, 20000);
  exact.generate(clustering_, shapes(tracks));
  EXPECT_TRUE(of_kind(exact, HypothesisKind::kComposite).empty());
}

// A person touching a table: one cluster overlapping largely with both tracks is split, each
// cell going to the nearest track; the parts are disjoint and make up the cluster.
TEST_F(HypothesesFixture, SplitDividesOneClusterBetweenTwoTracks) {
  fill({{60, 40, 69, 45}, {57, 42, 59, 44}});
  ASSERT_EQ(clustering_.clusters().size(), 1U);
  // The person walked up to the table; both are predicted where they are.
  const std::vector<std::vector<GridCell>> tracks{cells_of({{60, 40, 69, 45}}),
                                                  cells_of({{57, 42, 59, 44}})};
  HypothesisGenerator gen(HypothesisParams{}, geometry_, 512, 16, 20000);
  gen.generate(clustering_, shapes(tracks));
  const auto parts = of_kind(gen, HypothesisKind::kSplit);
  ASSERT_EQ(parts.size(), 2U);
  std::set<std::pair<int, int>> all;
  for (const Hypothesis* h : parts) {
    EXPECT_EQ(h->member_count, 1);
    EXPECT_EQ(h->members[0], 0U);
    for (const GridCell& c : h->cells) EXPECT_TRUE(all.insert({c.ix, c.iy}).second);
    if (h->made_for_track == 1) {
      EXPECT_EQ(h->cells.size(), 9U);  // the person: x 57..59
      for (const GridCell& c : h->cells) EXPECT_LE(c.ix, 59);
    } else {
      EXPECT_EQ(h->made_for_track, 0);
      EXPECT_EQ(h->cells.size(), 60U);  // the table
    }
  }
  EXPECT_EQ(all.size(), 69U);
  EXPECT_NE(parts[0]->part, parts[1]->part);
}

// A tentative track (may_split false) does not make a cluster split.
TEST_F(HypothesesFixture, NoSplitForATentativeTrack) {
  fill({{60, 40, 69, 45}, {57, 42, 59, 44}});
  const std::vector<std::vector<GridCell>> cells{cells_of({{60, 40, 69, 45}}),
                                                 cells_of({{56, 42, 58, 44}})};
  auto tracks = shapes(cells);
  tracks[1].may_split = false;
  HypothesisGenerator gen(HypothesisParams{}, geometry_, 512, 16, 20000);
  gen.generate(clustering_, tracks);
  EXPECT_TRUE(of_kind(gen, HypothesisKind::kSplit).empty());
}

// Switched off (the baseline method), no composite or split hypothesis is added.
TEST_F(HypothesesFixture, SwitchedOffAddsNothing) {
  fill({{50, 50, 51, 51}, {55, 50, 56, 51}, {60, 40, 69, 45}, {57, 42, 59, 44}});
  const std::vector<std::vector<GridCell>> tracks{
      cells_of({{50, 50, 56, 51}}), cells_of({{60, 40, 69, 45}}), cells_of({{56, 42, 58, 44}})};
  HypothesisParams p;
  HypothesisGenerator full(p, geometry_, 512, 16, 20000);
  full.generate(clustering_, shapes(tracks));
  EXPECT_EQ(of_kind(full, HypothesisKind::kComposite).size(), 1U);
  EXPECT_EQ(of_kind(full, HypothesisKind::kSplit).size(), 2U);
  p.composite_enabled = false;
  p.split_enabled = false;
  HypothesisGenerator off(p, geometry_, 512, 16, 20000);
  off.generate(clustering_, shapes(tracks));
  EXPECT_EQ(off.hypotheses().size(), clustering_.clusters().size());
}

// Beyond max_extra_hypotheses, composite and split hypotheses are dropped and counted.
TEST_F(HypothesesFixture, ExtraHypothesesBeyondTheBoundAreCounted) {
  fill({{50, 50, 51, 51}, {55, 50, 56, 51}, {60, 40, 69, 45}, {57, 42, 59, 44}});
  const std::vector<std::vector<GridCell>> tracks{
      cells_of({{50, 50, 56, 51}}), cells_of({{60, 40, 69, 45}}), cells_of({{56, 42, 58, 44}})};
  HypothesisParams p;
  p.max_extra_hypotheses = 1;
  HypothesisGenerator gen(p, geometry_, 512, 16, 20000);
  gen.generate(clustering_, shapes(tracks));
  EXPECT_EQ(gen.hypotheses().size(), clustering_.clusters().size() + 1);
  EXPECT_EQ(gen.counters().overflow, 2U);
}

// With the grid, split parts carry their exact per-sensor point counts and heights; without, a
// part gets its cluster's counts in proportion to its cells.
TEST_F(HypothesesFixture, SplitPartsGetExactFeaturesFromTheGrid) {
  // Sensor 1 (3 points per cell, z = 1.2) sees only the person.
  fill({{60, 40, 69, 45}, {57, 42, 59, 44}}, {{57, 42, 59, 44}});
  const std::vector<std::vector<GridCell>> tracks{cells_of({{60, 40, 69, 45}}),
                                                  cells_of({{57, 42, 59, 44}})};
  HypothesisGenerator gen(HypothesisParams{}, geometry_, 512, 16, 20000);
  gen.generate(clustering_, shapes(tracks), &grid_);
  for (const Hypothesis* h : of_kind(gen, HypothesisKind::kSplit)) {
    if (h->made_for_track == 1) {
      EXPECT_EQ(h->features.points_per_sensor[0], 9U);
      EXPECT_EQ(h->features.points_per_sensor[1], 27U);
      EXPECT_EQ(h->features.sensor_mask, 3U);
      EXPECT_FLOAT_EQ(h->features.max_z_m, 1.2F);
    } else {
      EXPECT_EQ(h->features.points_per_sensor[0], 60U);
      EXPECT_EQ(h->features.points_per_sensor[1], 0U);
      EXPECT_EQ(h->features.sensor_mask, 1U);
      EXPECT_FLOAT_EQ(h->features.max_z_m, 0.3F);
    }
  }
  HypothesisGenerator approx(HypothesisParams{}, geometry_, 512, 16, 20000);
  approx.generate(clustering_, shapes(tracks));
  for (const Hypothesis* h : of_kind(approx, HypothesisKind::kSplit)) {
    if (h->made_for_track != 1) continue;
    EXPECT_EQ(h->features.points_per_sensor[0], 9U);  // 69 * 9 / 69
    EXPECT_EQ(h->features.points_per_sensor[1], 4U);  // round(27 * 9 / 69)
    EXPECT_FLOAT_EQ(h->features.max_z_m, 1.2F);       // the cluster's
  }
}

}  // namespace
}  // namespace safetrack
