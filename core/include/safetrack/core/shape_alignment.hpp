#pragma once
// Shape alignment: the integer cell displacement that lays a track's predicted shape best onto a
// hypothesis shape (a cluster's cells), found by branch and bound over the displacements.
//
// Why: the centroid of what a sensor sees moves when a different part of an object becomes
// visible (an object entering a field of view, a partial occlusion, a table whose legs hide each
// other). Taking that centroid jump as motion makes static objects "move". Aligning the shapes
// instead measures how the object itself moved: the tracker (core/tracker.*) corrects the track's
// measured position by the displacement,
//
//   measured position = predicted position + (dx, dy) * grid resolution,
//
// rather than trusting the raw centroid.
//
// What is maximised. Both shapes are sets of grid cells (duplicates count once: a rotated track
// shape may map two cells onto one). For a displacement d = (dx, dy),
//
//   overlap(d) = | { t in T : t + d in H } |        T: track shape, H: hypothesis shape
//
// over the square |dx|, |dy| <= R (R = search_radius_cells). Ties are broken toward the smallest
// displacement: the key (dx^2 + dy^2, dx, dy) is compared lexicographically, so d = (0, 0) wins
// every tie it takes part in and a static object never drifts by a tie.
//
// Branch and bound. A node is a box of displacements D = [x0, x1] x [y0, y1]. Let S be the shape
// with fewer cells and L the other one. Any d in D can give S's cell s an overlap only if the
// window s + D (an axis-aligned rectangle of cells) holds a cell of L, so
//
//   ub(D) = | { s in S : (s + D) meets L } |  >=  max over d in D of overlap(d)
//
// and ub of a single displacement is its overlap exactly. Each test "(s + D) meets L" is four
// lookups in a summed-area table of L:
//
//        x0+s.x       x1+s.x
//   y1+s.y +-----------+           count(window) = P[y1+1][x1+1] - P[y0][x1+1]
//          |  window   |                         - P[y1+1][x0]   + P[y0][x0]
//   y0+s.y +-----------+           (P: prefix sums of L's occupancy, region-local coordinates)
//
// The search starts from d = 0 (exact), then walks the boxes depth first, splitting each into up
// to four halves and visiting the child with the highest bound first. A box is pruned when its
// bound cannot beat the best so far: bound < best, or bound == best and no displacement in it
// comes before the best in the tie order. A bound pass stops early once the cells left cannot lift
// it to the needed value. The result equals align_shapes_brute_force() exactly, ties included.
#include <cstdint>
#include <span>
#include <vector>

#include "safetrack/core/clustering.hpp"
#include "safetrack/core/param_archive.hpp"
#include "safetrack/core/types.hpp"

namespace safetrack {

struct AlignmentParams {
  int search_radius_cells{5};  ///< displacements with |dx|, |dy| up to this are searched [cells]
  int max_shape_cells{8192};   ///< workspace capacity: distinct cells per shape [cells]
  /// Workspace capacity: the region rasterised (the larger shape's cells within the radius of the
  /// smaller one's bounding box) may hold up to (max_extent_cells + 1)^2 cells [cells].
  int max_extent_cells{256};

  template <typename Archive>
  void serialize(Archive& a) {
    a("search_radius_cells", search_radius_cells, Bounds{0, 64},
      "largest displacement per axis the shape alignment searches [cells]");
    a("max_shape_cells", max_shape_cells, Bounds{1, 1 << 20},
      "largest shape the alignment workspace holds; larger shapes are not aligned [cells]");
    a("max_extent_cells", max_extent_cells, Bounds{1, 4096},
      "the alignment rasterises regions of up to (this + 1)^2 cells; larger ones are not "
      "aligned [cells]");
  }
};

enum class AlignmentStatus : std::uint8_t {
  kAligned = 0,     ///< the best displacement was found; the shapes share overlap_cells cells
  kNoOverlap = 1,   ///< no displacement within the radius makes the shapes meet; d = (0, 0)
  kEmptyShape = 2,  ///< a shape has no cells; d = (0, 0)
  kTooLarge = 3,  ///< a shape or the radius exceeds the workspace capacity; d = (0, 0), unsearched
};

struct AlignmentResult {
  AlignmentStatus status{AlignmentStatus::kEmptyShape};
  int dx_cells{0};  ///< hypothesis ~ track + (dx, dy) [cells]
  int dy_cells{0};
  int overlap_cells{0};       ///< cells the shapes share at (dx, dy)
  int zero_overlap_cells{0};  ///< cells the shapes share at (0, 0)
  int track_cells{0};         ///< distinct cells of the track shape
  int hypothesis_cells{0};    ///< distinct cells of the hypothesis shape
  /// Boxes of displacements (or single displacements) whose bound or overlap was computed; each
  /// is one pass over the smaller shape. Brute force: (2R + 1)^2.
  int nodes_expanded{0};

  bool aligned() const { return status == AlignmentStatus::kAligned; }
};

namespace detail {
struct AlignmentNode {
  int x0, x1, y0, y1;  ///< box of displacements, inclusive [cells]
  int bound;           ///< upper bound of the overlap in the box [cells]
};
struct AlignmentLocalCell {
  std::int32_t x, y;  ///< cell in region-local coordinates
};
}  // namespace detail

/// Scratch memory of the alignment, sized once for the largest shapes and radius.
class AlignmentWorkspace {
 public:
  /// @note Allocates here, for the capacities in `params`; align_shapes() and
  ///       align_shapes_brute_force() never allocate.
  explicit AlignmentWorkspace(const AlignmentParams& params);

 private:
  friend class AlignmentSearch;
  int max_radius_;
  std::size_t max_cells_;
  std::size_t max_area_;
  std::vector<GridCell> track_;                    ///< distinct cells of the track shape
  std::vector<GridCell> hypothesis_;               ///< distinct cells of the hypothesis shape
  std::vector<detail::AlignmentLocalCell> small_;  ///< the smaller shape, region-local
  std::vector<std::int32_t> sat_;     ///< summed-area table of the larger shape over the region
  std::vector<std::uint8_t> bitmap_;  ///< occupancy of the larger shape (brute force)
  std::vector<detail::AlignmentNode> stack_;
  std::vector<detail::AlignmentNode> children_;
};

/// Best displacement of `track_shape` onto `hypothesis_shape` by branch and bound.
/// Pure and allocation-free. The radius and shapes must fit the workspace's capacity, otherwise
/// the status is kTooLarge and d = (0, 0).
AlignmentResult align_shapes(std::span<const GridCell> track_shape,
                             std::span<const GridCell> hypothesis_shape,
                             const AlignmentParams& params, AlignmentWorkspace& workspace);

/// The same result by trying every displacement: the reference for tests and the benchmark.
AlignmentResult align_shapes_brute_force(std::span<const GridCell> track_shape,
                                         std::span<const GridCell> hypothesis_shape,
                                         const AlignmentParams& params,
                                         AlignmentWorkspace& workspace);

/// Geometry of a robot-centred grid: cell (ix, iy) has its centre at
/// (origin + (ix + 0.5) * resolution, origin + (iy + 0.5) * resolution).
struct CellGeometry {
  double origin_m{-8.0};
  double resolution_m{0.1};
  int cells_per_side{160};
};

/// Predicts a track's shape into the current grid, for align_shapes(): each cell centre of the
/// previous cycle is shifted by (shift_x_m, shift_y_m) (velocity * dt, in the previous frame),
/// moved into the current base frame (`T_prev_curr`: the current frame in the previous one, from
/// odometry) and rounded to its cell. Cells that leave the grid are dropped; a rotation may map two
/// cells onto one (the alignment counts them once).
/// @return the number of cells written (at most out.size()).
std::size_t predict_shape(std::span<const GridCell> cells, const CellGeometry& geometry,
                          const Pose2D& T_prev_curr, double shift_x_m, double shift_y_m,
                          std::span<GridCell> out);

}  // namespace safetrack
