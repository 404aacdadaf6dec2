#pragma once
// Shape alignment as the tracker's measurement refinement (step 7 of the method). For every
// associated (track, hypothesis) pair the tracker asks where the object is. Branch and bound
// (shape_alignment.hpp) finds the cell displacement d that lays a kept shape best onto the
// measured shape: d is how the object itself moved. The centroid says the same unless a different
// part of the object became visible. Two kept shapes are compared, the reference first:
//
// 1. The reference (reference.enabled). Per track (keyed by id, a fixed pool of
//    reference.max_tracks slots of reference.max_cells cells each, least recently used evicted)
//    the aligner keeps a reference shape and the track position when it was taken, in the
//    tracker's odometry frame; each cycle both are moved into the current frame from the
//    original cells (ShapeAlignmentQuery::T_odom_curr: one rounding, none accumulated).
//
//      e = centroid(measured) - (reference position + d_ref * resolution)
//      if latched or |e| > reference.jump_m:       (the visible part changed since the reference)
//          position = reference position + d_ref * resolution;  latched
//
//    Why a reference: a visible part that changes slowly (the robot driving along a wall whose
//    end is cut by the grid edge: the centroid slides 2.5 cm per cycle) stays below any per-cycle
//    threshold, so the track drifts with the centroid and becomes "moving". Against a reference
//    the drift accumulates while d_ref stays 0, and is caught once it reaches jump_m. Latching
//    (once caught, the reference position is used until the reference is re-taken) avoids a saw
//    tooth of drift and snap-back; a re-taken reference inherits the latch unless the object moved.
//    The reference is re-taken (from the measured shape and this cycle's measured position) when
//    it does not align (overlap < min_overlap_share of the smaller shape, fewer than min_cells,
//    nothing found), when |d_ref| exceeds reference.max_offset_cells on an axis (the object
//    moves: the latch is released and the centroid used, so a moving object is never measured by
//    a chain of quantised displacements whose errors would add up), after an odometry reset, or
//    when the track had no reference. Shapes with fewer than reference.min_cells cells (people:
//    a few feet cells whose centroid is the better measurement) take no reference.
//
// 2. The last shape (moved by the robot's motion only), as before:
//
//      centroid shift = centroid(measured) - centroid(last shape)
//      if |centroid shift - d * resolution| > max_centroid_jump_m:   (the visible part changed)
//          position = the track's last position + d * resolution
//      else:                                                         (agreement: keep sub-cell
//          position = centroid                                         precision of the centroid)
//
// So a static box whose visible part grows or shrinks (half occluded, entering a field of view)
// keeps its position although its centroid jumps, while a walking person, whose motion per cycle
// is below one cell, is still measured at its centroid (a cell-quantised measurement would hold
// its velocity at zero). The centroid is also used when the shapes share too little (overlap <
// min_overlap_share of the smaller shape: a different object or part), when a shape has fewer than
// min_cells cells, or when the search found nothing.
#include <vector>

#include "safetrack/core/param_archive.hpp"
#include "safetrack/core/shape_alignment.hpp"
#include "safetrack/core/tracker.hpp"

namespace safetrack {

/// The per-track reference shape of the alignment (see the header comment, step 1).
struct ReferenceShapeParams {
  bool enabled{true};       ///< false: only the last shape is aligned (per-cycle check)
  int min_cells{17};        ///< shapes with fewer distinct cells take no reference [cells]
  int max_cells{1024};      ///< capacity of one reference; larger shapes take none [cells]
  int max_tracks{256};      ///< references kept (least recently used evicted) [tracks]
  double jump_m{0.10};      ///< centroid drift against the reference that latches it [m]
  int max_offset_cells{2};  ///< |d_ref| beyond this on an axis: the object moves [cells]

  template <typename Archive>
  void serialize(Archive& a) {
    a("enabled", enabled, kAny,
      "keep per track a reference shape and position and align it with the measured shape, so "
      "that a slow drift of the visible part accumulates and is caught; false: only the last "
      "cycle's shape is aligned");
    a("min_cells", min_cells, Bounds{1, 100000},
      "shapes with fewer distinct cells take no reference (people: their centroid is the better "
      "measurement) [cells]");
    a("max_cells", max_cells, Bounds{1, 1 << 20},
      "cells one reference holds (allocated per slot at start); larger shapes take none [cells]");
    a("max_tracks", max_tracks, Bounds{1, 65535},
      "references kept, one per track, the least recently used evicted; set to "
      "tracking.max_tracks [tracks]");
    a("jump_m", jump_m, Bounds{0.0, 10.0},
      "when the measured centroid has drifted by more than this against the reference beyond "
      "the aligned displacement, the visible part changed: the track is measured at the "
      "reference position moved by the aligned displacement until the reference is re-taken [m]");
    a("max_offset_cells", max_offset_cells, Bounds{0, 64},
      "an aligned displacement beyond this (either axis) from the reference means the object "
      "moves: the reference is re-taken at the centroid [cells]");
  }
};

struct TrackAlignmentParams {
  bool enabled{true};  ///< false: the tracker measures hypothesis centroids (the baseline)
  double min_overlap_share{0.5};     ///< of the smaller shape's cells, to trust the alignment [1]
  int min_cells{3};                  ///< shapes with fewer distinct cells are not aligned [cells]
  double max_centroid_jump_m{0.15};  ///< centroid shift beyond the aligned one = shape change [m]
  AlignmentParams search;
  ReferenceShapeParams reference;

  template <typename Archive>
  void serialize(Archive& a) {
    a("enabled", enabled, kAny,
      "correct measured positions by aligning the track's shape with the measured shape; false: "
      "use the measured centroid (the baseline)");
    a("min_overlap_share", min_overlap_share, Bounds{0.0, 1.0},
      "the aligned shapes must share at least this share of the smaller shape's cells, otherwise "
      "the centroid is used [1]");
    a("min_cells", min_cells, Bounds{1, 10000},
      "shapes with fewer distinct cells are not aligned (the centroid is used) [cells]");
    a("max_centroid_jump_m", max_centroid_jump_m, Bounds{0.0, 10.0},
      "when the measured centroid moved by more than this beyond the aligned displacement, the "
      "visible part of the object changed: the track moves by the aligned displacement instead "
      "[m]");
    a.nested("search", search);
    a.nested("reference", reference);
  }
};

/// ShapeAligner by branch and bound. Owns its workspace and reference pool: allocates in the
/// constructor only.
class BranchAndBoundAligner final : public ShapeAligner {
 public:
  explicit BranchAndBoundAligner(const TrackAlignmentParams& params);

  ShapeAlignmentResult align(const ShapeAlignmentQuery& query) override;

  /// The last align() call's search result, for tests and diagnostics.
  const AlignmentResult& last() const { return last_; }
  /// Measurements corrected so far (the centroid jumped against the aligned shapes).
  std::uint64_t corrections() const { return corrections_; }
  /// Measurements taken from a latched reference so far.
  std::uint64_t reference_corrections() const { return reference_corrections_; }
  /// References taken (first or re-taken) so far.
  std::uint64_t references_taken() const { return references_taken_; }

 private:
  struct Reference {
    std::uint64_t track_id{0};  ///< 0: free
    std::uint64_t last_cycle{0};
    std::uint64_t odometry_resets{0};
    Pose2D T_odom_ref;  ///< the base frame the cells are in
    Eigen::Vector2d position_odom{Eigen::Vector2d::Zero()};
    std::uint32_t count{0};  ///< cells at [slot * max_cells, ...)
    bool latched{false};
  };

  ShapeAlignmentResult align_last(const ShapeAlignmentQuery& query);
  void take_reference(Reference& ref, std::span<GridCell> stored, const ShapeAlignmentQuery& query,
                      const Eigen::Vector2d& position, bool latched);
  Reference* find_or_claim(std::uint64_t track_id, std::uint64_t cycle);
  Eigen::Vector2d cell_centroid(std::span<const GridCell> cells, const GridGeometry& g) const;

  TrackAlignmentParams params_;
  AlignmentWorkspace workspace_;
  AlignmentResult last_;
  std::vector<Reference> references_;
  std::vector<GridCell> reference_cells_;  ///< max_tracks * max_cells
  std::vector<GridCell> moved_;            ///< a reference in the current frame (scratch)
  std::uint64_t corrections_{0};
  std::uint64_t reference_corrections_{0};
  std::uint64_t references_taken_{0};
};

}  // namespace safetrack
