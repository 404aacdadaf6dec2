// Shape alignment (core/shape_alignment.hpp): branch and bound against brute force and a plain
// set-based reference, the tie order, the half-occluded static box, capacities and allocations.
#include "safetrack/core/shape_alignment.hpp"
#include "safetrack/core/track_alignment.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <random>
#include <set>
#include <tuple>
#include <utility>
#include <vector>

#include "alloc_counter.hpp"

namespace safetrack {
namespace {

using Cells = std::vector<GridCell>;

GridCell cell(int x, int y) {
  return GridCell{static_cast<std::int16_t>(x), static_cast<std::int16_t>(y)};
}

/// A filled rectangle of cells [x0, x1] x [y0, y1].
Cells rect(int x0, int y0, int x1, int y1) {
  Cells c;
  for (int y = y0; y <= y1; ++y) {
    for (int x = x0; x <= x1; ++x) c.push_back(cell(x, y));
  }
  return c;
}

Cells shifted(const Cells& in, int dx, int dy) {
  Cells out;
  for (const GridCell& c : in) out.push_back(cell(c.ix + dx, c.iy + dy));
  return out;
}

/// The definition, literally: every displacement, sets of cells, tie order (d^2, dx, dy).
struct Reference {
  int dx{0};
  int dy{0};
  int overlap{0};
};
Reference reference_alignment(const Cells& track, const Cells& hypothesis, int radius) {
  std::set<std::pair<int, int>> h;
  for (const GridCell& c : hypothesis) h.insert({c.ix, c.iy});
  std::set<std::pair<int, int>> t;
  for (const GridCell& c : track) t.insert({c.ix, c.iy});
  Reference best{0, 0, -1};
  for (int dx = -radius; dx <= radius; ++dx) {
    for (int dy = -radius; dy <= radius; ++dy) {
      int overlap = 0;
      for (const auto& [x, y] : t) overlap += h.count({x + dx, y + dy}) != 0 ? 1 : 0;
      const auto key = [](int x, int y) { return std::tuple(x * x + y * y, x, y); };
      if (overlap > best.overlap ||
          (overlap == best.overlap && key(dx, dy) < key(best.dx, best.dy))) {
        best = {dx, dy, overlap};
      }
    }
  }
  if (best.overlap <= 0) return {0, 0, 0};
  return best;
}

/// A random blob: a random walk of `n` steps from (x, y), kept inside a box of `spread` cells.
Cells random_blob(std::mt19937& rng, int x, int y, int n, int spread) {
  Cells c;
  std::uniform_int_distribution<int> step(-1, 1);
  int cx = x;
  int cy = y;
  for (int i = 0; i < n; ++i) {
    c.push_back(cell(cx, cy));
    cx = std::clamp(cx + step(rng), x - spread, x + spread);
    cy = std::clamp(cy + step(rng), y - spread, y + spread);
  }
  return c;
}

/// Random scattered cells (not connected), for the worst case of the bound.
Cells random_scatter(std::mt19937& rng, int x, int y, int n, int spread) {
  Cells c;
  std::uniform_int_distribution<int> d(-spread, spread);
  for (int i = 0; i < n; ++i) c.push_back(cell(x + d(rng), y + d(rng)));
  return c;
}

// Branch and bound returns exactly what brute force and the set-based definition return,
// displacement (ties included) and overlap, over many random shape pairs and radii.
TEST(ShapeAlignment, BranchAndBoundEqualsBruteForceOnRandomShapes) {
  std::mt19937 rng(12345);
  AlignmentParams params;
  params.search_radius_cells = 8;
  AlignmentWorkspace ws(params);
  std::uniform_int_distribution<int> size(1, 40);
  std::uniform_int_distribution<int> offset(-7, 7);
  std::uniform_int_distribution<int> radius(0, 8);
  std::uniform_int_distribution<int> kind(0, 2);
  for (int trial = 0; trial < 3000; ++trial) {
    const int k = kind(rng);
    const Cells track = k == 0   ? random_blob(rng, 80, 80, size(rng), 6)
                        : k == 1 ? random_scatter(rng, 80, 80, size(rng), 6)
                                 : rect(78, 79, 78 + size(rng) % 8, 80 + size(rng) % 5);
    // The hypothesis: the track moved and partly re-drawn, or an unrelated shape.
    Cells hyp = shifted(track, offset(rng), offset(rng));
    if (trial % 3 == 0) hyp.resize((hyp.size() + 1) / 2);
    if (trial % 5 == 0) {
      const Cells extra = random_blob(rng, 80 + offset(rng), 80 + offset(rng), size(rng), 4);
      hyp.insert(hyp.end(), extra.begin(), extra.end());
    }
    if (trial % 7 == 0) hyp = random_scatter(rng, 80, 80, size(rng), 9);
    params.search_radius_cells = radius(rng);
    const AlignmentResult bb = align_shapes(track, hyp, params, ws);
    const AlignmentResult bf = align_shapes_brute_force(track, hyp, params, ws);
    const Reference ref = reference_alignment(track, hyp, params.search_radius_cells);
    ASSERT_EQ(bb.dx_cells, bf.dx_cells) << "trial " << trial;
    ASSERT_EQ(bb.dy_cells, bf.dy_cells) << "trial " << trial;
    ASSERT_EQ(bb.overlap_cells, bf.overlap_cells) << "trial " << trial;
    ASSERT_EQ(bb.status, bf.status) << "trial " << trial;
    ASSERT_EQ(bb.zero_overlap_cells, bf.zero_overlap_cells) << "trial " << trial;
    ASSERT_EQ(bf.dx_cells, ref.dx) << "trial " << trial;
    ASSERT_EQ(bf.dy_cells, ref.dy) << "trial " << trial;
    ASSERT_EQ(bf.overlap_cells, ref.overlap) << "trial " << trial;
  }
}

// A shape moved by (3, -2) is found at (3, -2) with its full overlap.
TEST(ShapeAlignment, FindsAPureTranslation) {
  AlignmentParams params;
  AlignmentWorkspace ws(params);
  std::mt19937 rng(7);
  const Cells track = random_blob(rng, 50, 50, 12, 3);
  const Cells hyp = shifted(track, 3, -2);
  const AlignmentResult r = align_shapes(track, hyp, params, ws);
  ASSERT_TRUE(r.aligned());
  EXPECT_EQ(r.dx_cells, 3);
  EXPECT_EQ(r.dy_cells, -2);
  EXPECT_EQ(r.overlap_cells, r.track_cells);
}

// The displacement maps the track onto the hypothesis (hypothesis = track + d) whichever shape
// is the smaller one (the search runs over -d internally when the hypothesis is smaller).
TEST(ShapeAlignment, SignIsTrackToHypothesisWhicheverShapeIsSmaller) {
  AlignmentParams params;
  AlignmentWorkspace ws(params);
  const Cells big = rect(10, 10, 19, 14);     // 50 cells
  const Cells inside = rect(12, 11, 14, 13);  // 9 cells, inside big
  const AlignmentResult a = align_shapes(inside, big, params, ws);
  const AlignmentResult b = align_shapes(big, inside, params, ws);
  EXPECT_EQ(a.overlap_cells, 9);
  EXPECT_EQ(b.overlap_cells, 9);
  EXPECT_EQ(a.dx_cells, 0);
  EXPECT_EQ(b.dx_cells, 0);
  // Columns 20..22, rows 10..12: just right of big. Big covers them from dx = +3 (dy in -2..0).
  const Cells outside = rect(20, 10, 22, 12);
  const AlignmentResult c = align_shapes(big, outside, params, ws);
  ASSERT_TRUE(c.aligned());
  EXPECT_EQ(c.overlap_cells, 9);
  EXPECT_EQ(c.dx_cells, 3);
  EXPECT_EQ(c.dy_cells, 0);
  // The other way round: the opposite displacement (dy in 0..2, smallest 0).
  const AlignmentResult d = align_shapes(outside, big, params, ws);
  ASSERT_TRUE(d.aligned());
  EXPECT_EQ(d.overlap_cells, 9);
  EXPECT_EQ(d.dx_cells, -3);
  EXPECT_EQ(d.dy_cells, 0);
}

// A tie is always broken toward zero: a uniform wall segment slid along itself overlaps the same
// at several displacements, and d = 0 wins.
TEST(ShapeAlignment, TiesGoToTheSmallestDisplacement) {
  AlignmentParams params;
  AlignmentWorkspace ws(params);
  const Cells wall = rect(0, 40, 99, 40);      // 100 cells along x
  const Cells visible = rect(20, 40, 59, 40);  // 40 cells: fits at many shifts
  const AlignmentResult r = align_shapes(wall, visible, params, ws);
  ASSERT_TRUE(r.aligned());
  EXPECT_EQ(r.overlap_cells, 40);
  EXPECT_EQ(r.dx_cells, 0);
  EXPECT_EQ(r.dy_cells, 0);
  // With d = 0 out of the tie, the nearest tying displacement is chosen, and of equal norms the
  // one with the smaller (dx, dy).
  const Cells two = {cell(0, 0), cell(2, 0)};
  const Cells one = {cell(1, 0)};
  const AlignmentResult s = align_shapes(two, one, params, ws);
  EXPECT_EQ(s.overlap_cells, 1);
  EXPECT_EQ(s.dx_cells, -1);  // (-1, 0) and (1, 0) tie in norm; -1 < 1
  EXPECT_EQ(s.dy_cells, 0);
}

// The property the tracker needs: a static box whose visible part shrinks from full to half over
// cycles (an occluder sliding in front of it) has an apparent centroid motion, but the aligned
// displacement is 0 in every cycle and the corrected position stays put.
TEST(ShapeAlignment, CancelsTheApparentMotionOfAHalfOccludedStaticBox) {
  AlignmentParams params;
  AlignmentWorkspace ws(params);
  constexpr double kRes = 0.1;
  // A 1.0 m x 0.6 m box: columns 60..69, rows 80..85; an occluder hides one more column per cycle
  // from the right, down to half the box.
  auto visible = [](int hidden_columns) { return rect(60, 80, 69 - hidden_columns, 85); };
  auto centroid_x = [&](const Cells& c) {
    double x = 0.0;
    for (const GridCell& g : c) x += (g.ix + 0.5) * kRes;
    return x / static_cast<double>(c.size());
  };
  Cells track_shape = visible(0);
  const double start_x = centroid_x(track_shape);
  double corrected_x = start_x;  // the track's position, corrected by the alignment
  for (int hidden = 1; hidden <= 5; ++hidden) {
    const Cells hyp = visible(hidden);
    // Static track, robot still: the predicted track shape is last cycle's footprint.
    const AlignmentResult r = align_shapes(track_shape, hyp, params, ws);
    ASSERT_TRUE(r.aligned()) << hidden;
    EXPECT_EQ(r.dx_cells, 0) << hidden;
    EXPECT_EQ(r.dy_cells, 0) << hidden;
    EXPECT_EQ(r.overlap_cells, static_cast<int>(hyp.size()));
    corrected_x += r.dx_cells * kRes;
    track_shape = hyp;  // the footprint the tracker keeps for the next cycle
  }
  const double centroid_jump = start_x - centroid_x(visible(5));
  EXPECT_NEAR(centroid_jump, 0.25, 1e-9);  // the raw centroid walked 0.25 m
  EXPECT_DOUBLE_EQ(corrected_x, start_x);  // the aligned position did not move
}

// The same box, now really moving one cell right per cycle while a fixed occluder hides more of
// its left side: the alignment measures the true motion (1 cell per cycle, the smallest of the
// tying displacements), the visible part's centroid 1.5 cells per cycle.
TEST(ShapeAlignment, MeasuresTrueMotionOfAPartlyOccludedMovingBox) {
  AlignmentParams params;
  AlignmentWorkspace ws(params);
  auto visible = [](int k) { return rect(60 + 2 * k, 80, 69 + k, 85); };  // box at +k, left hidden
  Cells track_shape = visible(0);
  for (int k = 1; k <= 4; ++k) {
    const Cells hyp = visible(k);
    const AlignmentResult r = align_shapes(track_shape, hyp, params, ws);
    ASSERT_TRUE(r.aligned());
    EXPECT_EQ(r.dx_cells, 1) << k;
    EXPECT_EQ(r.dy_cells, 0) << k;
    EXPECT_EQ(r.overlap_cells, static_cast<int>(hyp.size())) << k;
    track_shape = hyp;
  }
}

// Branch and bound expands far fewer nodes than brute force on typical shapes.
TEST(ShapeAlignment, ExpandsFarFewerNodesThanBruteForceOnTypicalShapes) {
  AlignmentParams params;
  params.search_radius_cells = 5;
  AlignmentWorkspace ws(params);
  std::mt19937 rng(99);
  long bb_nodes = 0;
  long bf_nodes = 0;
  for (int trial = 0; trial < 200; ++trial) {
    // A person (two legs of 2-4 cells) that moved up to 2 cells, a table-leg set, a wall.
    Cells person = random_blob(rng, 80, 80, 4, 1);
    const Cells leg2 = random_blob(rng, 82, 80, 4, 1);
    person.insert(person.end(), leg2.begin(), leg2.end());
    std::uniform_int_distribution<int> move(-2, 2);
    const Cells moved = shifted(person, move(rng), move(rng));
    bb_nodes += align_shapes(person, moved, params, ws).nodes_expanded;
    bf_nodes += align_shapes_brute_force(person, moved, params, ws).nodes_expanded;
    const Cells wall = rect(20, 30, 119, 30);
    const Cells wall_part = rect(25 + move(rng), 30, 100 + move(rng), 30);
    bb_nodes += align_shapes(wall, wall_part, params, ws).nodes_expanded;
    bf_nodes += align_shapes_brute_force(wall, wall_part, params, ws).nodes_expanded;
  }
  EXPECT_EQ(bf_nodes, 400L * 121L);
  EXPECT_LT(bb_nodes * 3, bf_nodes) << bb_nodes << " vs " << bf_nodes;
}

// Empty shapes, shapes out of each other's reach and shapes beyond capacity each get their own
// status and d = 0.
TEST(ShapeAlignment, ReportsEmptyUnreachableAndTooLarge) {
  AlignmentParams params;
  params.max_shape_cells = 64;
  params.max_extent_cells = 32;
  AlignmentWorkspace ws(params);
  const Cells a = rect(10, 10, 12, 12);
  EXPECT_EQ(align_shapes(a, Cells{}, params, ws).status, AlignmentStatus::kEmptyShape);
  EXPECT_EQ(align_shapes(Cells{}, a, params, ws).status, AlignmentStatus::kEmptyShape);
  const AlignmentResult far = align_shapes(a, shifted(a, 20, 0), params, ws);
  EXPECT_EQ(far.status, AlignmentStatus::kNoOverlap);
  EXPECT_EQ(far.dx_cells, 0);
  const Cells big = rect(0, 0, 9, 9);  // 100 cells > 64
  EXPECT_EQ(align_shapes(big, a, params, ws).status, AlignmentStatus::kTooLarge);
  AlignmentParams wide = params;
  wide.search_radius_cells = params.search_radius_cells + 1;  // beyond the workspace's radius
  EXPECT_EQ(align_shapes(a, a, wide, ws).status, AlignmentStatus::kTooLarge);
  // The outline of a 30 x 30 box: 116 cells, but a region of 30 x 30 cells, beyond what a
  // workspace of max_extent_cells 16 rasterises ((16 + 1)^2 cells).
  AlignmentParams small_region;
  small_region.max_extent_cells = 16;
  AlignmentWorkspace ws_small(small_region);
  Cells outline;
  for (int i = 0; i < 30; ++i) {
    for (const GridCell c : {cell(i, 0), cell(i, 29), cell(0, i), cell(29, i)})
      outline.push_back(c);
  }
  EXPECT_EQ(align_shapes(outline, outline, small_region, ws_small).status,
            AlignmentStatus::kTooLarge);
  // A long thin wall fits: only the area counts.
  const Cells long_wall = rect(0, 0, 99, 0);  // region 100 x 1
  EXPECT_EQ(align_shapes(long_wall, long_wall, small_region, ws_small).status,
            AlignmentStatus::kAligned);
}

// Duplicated cells count once (a rotated, predicted track shape may contain duplicates).
TEST(ShapeAlignment, DuplicateCellsCountOnce) {
  AlignmentParams params;
  AlignmentWorkspace ws(params);
  Cells track = rect(10, 10, 11, 11);
  track.insert(track.end(), track.begin(), track.end());
  const AlignmentResult r = align_shapes(track, rect(10, 10, 11, 11), params, ws);
  EXPECT_EQ(r.track_cells, 4);
  EXPECT_EQ(r.overlap_cells, 4);
}

// After construction, aligning allocates nothing (the tracker calls it per associated pair on
// the hot path), for both searches and shapes up to capacity.
TEST(ShapeAlignment, AllocatesNothingAfterConstruction) {
  AlignmentParams params;
  AlignmentWorkspace ws(params);
  std::mt19937 rng(3);
  std::vector<std::pair<Cells, Cells>> pairs;
  for (int i = 0; i < 50; ++i) {
    const Cells t = random_blob(rng, 80, 80, 1 + i * 4, 10);
    pairs.emplace_back(t, shifted(t, i % 5 - 2, i % 3 - 1));
  }
  pairs.emplace_back(rect(0, 0, 150, 0), rect(3, 0, 140, 0));
  int sum = 0;
  std::size_t allocations = 0;
  {
    test::AllocationCounter counter;
    for (const auto& [t, h] : pairs) {
      sum += align_shapes(t, h, params, ws).overlap_cells;
      sum += align_shapes_brute_force(t, h, params, ws).overlap_cells;
    }
    allocations = counter.allocations();
  }
  EXPECT_EQ(allocations, 0U);
  EXPECT_GT(sum, 0);
  // A large radius over scattered cells (the deepest, least pruned search) stays within the
  // stack reserved at construction.
  AlignmentParams wide;
  wide.search_radius_cells = 32;
  AlignmentWorkspace ws_wide(wide);
  std::vector<std::pair<Cells, Cells>> scattered;
  for (int i = 0; i < 20; ++i) {
    scattered.emplace_back(random_scatter(rng, 80, 80, 30, 20),
                           random_scatter(rng, 80, 80, 30, 20));
  }
  {
    test::AllocationCounter counter;
    for (const auto& [t, h] : scattered) sum += align_shapes(t, h, wide, ws_wide).overlap_cells;
    allocations = counter.allocations();
  }
  EXPECT_EQ(allocations, 0U);
}

// predict_shape moves a footprint by the velocity shift and into the current frame: with the
// robot 0.3 m forward, a static shape appears 3 cells further back.
TEST(PredictShape, AppliesShiftAndEgoMotion) {
  const CellGeometry geo{-8.0, 0.1, 160};
  const Cells prev = rect(100, 80, 102, 81);
  Cells out(prev.size());
  std::size_t n = predict_shape(prev, geo, Pose2D{0.3, 0.0, 0.0}, 0.0, 0.0, out);
  ASSERT_EQ(n, prev.size());
  for (std::size_t i = 0; i < n; ++i) {
    EXPECT_EQ(out[i].ix, prev[i].ix - 3);
    EXPECT_EQ(out[i].iy, prev[i].iy);
  }
  // A walker moving at +y 1 m/s for 0.1 s, robot still: one cell up.
  n = predict_shape(prev, geo, Pose2D{}, 0.0, 0.1, out);
  ASSERT_EQ(n, prev.size());
  EXPECT_EQ(out[0].iy, prev[0].iy + 1);
  // The robot turned by +90 deg: a cell ahead of it (x > 0, y ~ 0) is now on its right (y < 0).
  const Cells ahead = {cell(120, 80)};  // centre (4.05, 0.05)
  n = predict_shape(ahead, geo, Pose2D{0.0, 0.0, std::numbers::pi / 2}, 0.0, 0.0, out);
  ASSERT_EQ(n, 1U);
  EXPECT_EQ(out[0].ix, 80);  // x = 0.05
  EXPECT_EQ(out[0].iy, 39);  // y = -4.05
  // Leaving the grid drops the cell.
  n = predict_shape(ahead, geo, Pose2D{-5.0, 0.0, 0.0}, 0.0, 0.0, out);
  EXPECT_EQ(n, 0U);
}

// ---- BranchAndBoundAligner with its per-track reference (track_alignment.hpp) -------------------

/// Drives the aligner like the tracker does for one track: each cycle the object's visible cells
/// (robot frame), the last shape moved by the robot's motion, the last position; returns the
/// positions measured, in the odometry frame.
class AlignerDriver {
 public:
  explicit AlignerDriver(const TrackAlignmentParams& p) : aligner_(p) {}

  /// `visible(k, robot_x)`: the object's cells in the robot frame at cycle k; the robot is at
  /// (robot_x, 0) in the odometry frame, driving along x.
  template <typename Visible>
  std::vector<double> run(int cycles, double robot_step_m, Visible visible, double* max_dev) {
    std::vector<double> xs;
    std::vector<GridCell> last;
    Eigen::Vector2d last_pos = Eigen::Vector2d::Zero();  // odometry frame
    *max_dev = 0.0;
    Eigen::Vector2d first = Eigen::Vector2d::Zero();
    for (int k = 0; k < cycles; ++k) {
      const double rx = robot_step_m * k;
      const std::vector<GridCell> cells = visible(k, rx);
      Eigen::Vector2d c = Eigen::Vector2d::Zero();
      for (const GridCell& g : cells)
        c += Eigen::Vector2d(geo_.center_x(g.ix), geo_.center_y(g.iy));
      c /= static_cast<double>(cells.size());
      Eigen::Vector2d z = c + Eigen::Vector2d(rx, 0.0);  // odometry frame
      if (k > 0) {
        std::vector<GridCell> previous;
        for (const GridCell& g : last) {
          GridCell m;
          if (geo_.cell_at(geo_.center_x(g.ix) - robot_step_m, geo_.center_y(g.iy), m)) {
            previous.push_back(m);
          }
        }
        ShapeAlignmentQuery q;
        q.track_id = 7;
        q.previous_cells = previous;
        q.predicted_cells = previous;
        q.measured_cells = cells;
        q.previous_position = last_pos - Eigen::Vector2d(rx, 0.0);
        q.predicted_position = q.previous_position;
        q.centroid = c;
        q.geometry = geo_;
        q.dt_s = 0.05;
        q.cycle = static_cast<std::uint64_t>(k);
        q.T_odom_curr = Pose2D{rx, 0.0, 0.0};
        const ShapeAlignmentResult r = aligner_.align(q);
        if (r.valid) z = r.position + Eigen::Vector2d(rx, 0.0);
      } else {
        first = z;
      }
      last = cells;
      last_pos = z;
      xs.push_back(z.x());
      *max_dev = std::max(*max_dev, (z - first).norm());
    }
    return xs;
  }
  const GridGeometry& geometry() const { return geo_; }
  BranchAndBoundAligner& aligner() { return aligner_; }

 private:
  GridGeometry geo_{};
  BranchAndBoundAligner aligner_;
};

TrackAlignmentParams without_reference() {
  TrackAlignmentParams p;
  p.reference.enabled = false;
  return p;
}

/// A wall along x at y = -5.45 m from x = -30 m to x = 3 m (odometry frame), seen while the robot
/// drives along it at 2.5 cm per cycle: its near part is cut by the grid edge (fixed in the robot
/// frame), so the visible part slides; its far end is the wall's end.
std::vector<GridCell> sliding_wall(const GridGeometry& g, double robot_x) {
  std::vector<GridCell> cells;
  GridCell c;
  for (double x = -30.0; x <= 3.0; x += 0.1) {
    if (g.cell_at(x - robot_x + 0.0001, -5.45, c)) cells.push_back(c);
  }
  return cells;
}

TEST(ReferenceAlignment, WallSeenWhileDrivingAlongItStaysPut) {
  double dev_ref = 0.0;
  double dev_last = 0.0;
  AlignerDriver with(TrackAlignmentParams{});
  with.run(
      200, 0.025, [&](int, double rx) { return sliding_wall(with.geometry(), rx); }, &dev_ref);
  AlignerDriver without(without_reference());
  without.run(
      200, 0.025, [&](int, double rx) { return sliding_wall(without.geometry(), rx); }, &dev_last);
  EXPECT_LE(dev_ref, 0.15) << "bounded by reference.jump_m plus a cell";
  EXPECT_GT(dev_last, 1.0) << "the per-cycle check alone lets the track drift with the centroid";
  EXPECT_GT(with.aligner().reference_corrections(), 100U);
}

/// A static 0.6 m x 0.6 m box (36 cells) whose visible part shrinks by one column every 4 cycles
/// (an occluder moving in front of it) down to half, then grows back: the centroid walks 0.3 m in
/// steps below the per-cycle threshold.
TEST(ReferenceAlignment, HalfOccludedStaticBoxKeepsItsPosition) {
  auto box = [](int k, double) {
    const int hidden = std::min(3, (k % 48) / 4 < 6 ? (k % 48) / 4 : 12 - (k % 48) / 4);
    std::vector<GridCell> cells;
    for (int ix = 100 + hidden; ix < 106; ++ix) {
      for (int iy = 60; iy < 66; ++iy) {
        cells.push_back({static_cast<std::int16_t>(ix), static_cast<std::int16_t>(iy)});
      }
    }
    return cells;
  };
  double dev_ref = 0.0;
  double dev_last = 0.0;
  AlignerDriver(TrackAlignmentParams{}).run(96, 0.0, box, &dev_ref);
  AlignerDriver(without_reference()).run(96, 0.0, box, &dev_last);
  EXPECT_LE(dev_ref, 0.11);
  EXPECT_GE(dev_last, 0.14) << "without the reference the track follows the centroid";
}

/// A rigid 20-cell object moving 5 cm per cycle (1 m/s) is measured moving: the reference is
/// re-taken as it moves and never holds it back.
TEST(ReferenceAlignment, MovingObjectIsStillMeasuredMoving) {
  auto mover = [](int k, double) {
    std::vector<GridCell> cells;
    const int x0 = 60 + static_cast<int>(std::floor(0.5 * k));
    for (int ix = x0; ix < x0 + 5; ++ix) {
      for (int iy = 70; iy < 74; ++iy) {
        cells.push_back({static_cast<std::int16_t>(ix), static_cast<std::int16_t>(iy)});
      }
    }
    return cells;
  };
  double dev = 0.0;
  AlignerDriver d(TrackAlignmentParams{});
  const std::vector<double> xs = d.run(40, 0.0, mover, &dev);
  EXPECT_NEAR(xs.back() - xs.front(), 0.1 * std::floor(0.5 * 39), 0.11);
  for (std::size_t k = 8; k < xs.size(); k += 4) EXPECT_GT(xs[k], xs[k - 4] + 0.1) << k;
}

TEST(ReferenceAlignment, AllocatesNothingPerCallAfterConstruction) {
  AlignerDriver d(TrackAlignmentParams{});
  const GridGeometry g = d.geometry();
  const std::vector<GridCell> a = sliding_wall(g, 0.0);
  const std::vector<GridCell> b = sliding_wall(g, 0.025);
  ShapeAlignmentQuery q;
  q.previous_cells = a;
  q.measured_cells = b;
  q.geometry = g;
  std::size_t n = 0;
  {
    test::AllocationCounter counter;
    for (std::uint64_t k = 1; k < 600; ++k) {
      q.track_id = k;  // more ids than slots: eviction
      q.cycle = k / 3;
      q.T_odom_curr = Pose2D{0.025 * static_cast<double>(k), 0.0, 0.0};
      (void)d.aligner().align(q);
    }
    n = counter.allocations();
  }
  EXPECT_EQ(n, 0U);
}

}  // namespace
}  // namespace safetrack
