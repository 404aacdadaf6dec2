#include "safetrack/core/track_alignment.hpp"

#include <algorithm>
#include <cmath>

#include "safetrack/core/pose2d.hpp"

namespace safetrack {

BranchAndBoundAligner::BranchAndBoundAligner(const TrackAlignmentParams& params)
    : params_(params), workspace_(params.search) {
  if (params_.reference.enabled) {
    const auto slots = static_cast<std::size_t>(std::max(params_.reference.max_tracks, 1));
    const auto cells = static_cast<std::size_t>(std::max(params_.reference.max_cells, 1));
    references_.resize(slots);
    reference_cells_.resize(slots * cells);
    moved_.reserve(cells);
  }
}

Eigen::Vector2d BranchAndBoundAligner::cell_centroid(std::span<const GridCell> cells,
                                                     const GridGeometry& g) const {
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  for (const GridCell& c : cells) sum += Eigen::Vector2d(g.center_x(c.ix), g.center_y(c.iy));
  return cells.empty() ? sum : Eigen::Vector2d(sum / static_cast<double>(cells.size()));
}

BranchAndBoundAligner::Reference* BranchAndBoundAligner::find_or_claim(std::uint64_t track_id,
                                                                       std::uint64_t cycle) {
  Reference* victim = nullptr;
  for (Reference& r : references_) {
    if (r.track_id == track_id) return &r;
    // Free slots first, then the least recently used one not used this cycle.
    if (r.last_cycle == cycle && r.track_id != 0) continue;
    if (victim == nullptr ||
        (victim->track_id != 0 && (r.track_id == 0 || r.last_cycle < victim->last_cycle))) {
      victim = &r;
    }
  }
  if (victim == nullptr) return nullptr;
  *victim = Reference{};
  victim->track_id = track_id;
  return victim;
}

ShapeAlignmentResult BranchAndBoundAligner::align_last(const ShapeAlignmentQuery& query) {
  last_ = align_shapes(query.previous_cells, query.measured_cells, params_.search, workspace_);
  if (!last_.aligned()) return {};
  const int smaller = std::min(last_.track_cells, last_.hypothesis_cells);
  if (smaller < params_.min_cells) return {};
  if (static_cast<double>(last_.overlap_cells) <
      params_.min_overlap_share * static_cast<double>(smaller)) {
    return {};
  }
  const Eigen::Vector2d previous_centroid = cell_centroid(query.previous_cells, query.geometry);
  const Eigen::Vector2d aligned_shift =
      query.geometry.resolution_m *
      Eigen::Vector2d(static_cast<double>(last_.dx_cells), static_cast<double>(last_.dy_cells));
  const Eigen::Vector2d centroid_shift = query.centroid - previous_centroid;
  if ((centroid_shift - aligned_shift).norm() <= params_.max_centroid_jump_m) return {};
  ++corrections_;
  ShapeAlignmentResult r;
  r.valid = true;
  r.position = query.previous_position + aligned_shift;
  return r;
}

ShapeAlignmentResult BranchAndBoundAligner::align(const ShapeAlignmentQuery& query) {
  const ReferenceShapeParams& rp = params_.reference;
  if (!rp.enabled || references_.empty() ||
      query.measured_cells.size() < static_cast<std::size_t>(std::max(rp.min_cells, 1))) {
    return align_last(query);
  }
  Reference* ref = find_or_claim(query.track_id, query.cycle);
  if (ref == nullptr) return align_last(query);
  ref->last_cycle = query.cycle;
  const GridGeometry& g = query.geometry;
  const auto cap = static_cast<std::size_t>(rp.max_cells);
  const std::span<GridCell> stored(reference_cells_.data() + (ref - references_.data()) * cap, cap);
  const Pose2D T_curr_odom = inverse(query.T_odom_curr);
  if (ref->count > 0 && ref->odometry_resets == query.odometry_resets) {
    // The reference in the current frame, from its original cells.
    const Pose2D T = compose(T_curr_odom, ref->T_odom_ref);  // T_curr_ref
    const double c = std::cos(T.yaw_rad);
    const double s = std::sin(T.yaw_rad);
    moved_.clear();
    for (std::uint32_t k = 0; k < ref->count; ++k) {
      const double x = g.center_x(stored[k].ix);
      const double y = g.center_y(stored[k].iy);
      GridCell cell;
      if (g.cell_at(T.x_m + c * x - s * y, T.y_m + s * x + c * y, cell)) moved_.push_back(cell);
    }
    const AlignmentResult a =
        align_shapes(moved_, query.measured_cells, params_.search, workspace_);
    const int smaller = std::min(a.track_cells, a.hypothesis_cells);
    const bool usable = a.aligned() && smaller >= params_.min_cells &&
                        static_cast<double>(a.overlap_cells) >=
                            params_.min_overlap_share * static_cast<double>(smaller);
    const bool moved_far =
        std::max(std::abs(a.dx_cells), std::abs(a.dy_cells)) > rp.max_offset_cells;
    const Eigen::Vector2d shift = g.resolution_m * Eigen::Vector2d(static_cast<double>(a.dx_cells),
                                                                   static_cast<double>(a.dy_cells));
    const double co = std::cos(T_curr_odom.yaw_rad);
    const double so = std::sin(T_curr_odom.yaw_rad);
    const Eigen::Vector2d& p = ref->position_odom;
    const Eigen::Vector2d p_ref(T_curr_odom.x_m + co * p.x() - so * p.y(),
                                T_curr_odom.y_m + so * p.x() + co * p.y());
    if (usable && !moved_far && !ref->latched) {
      // How far the measurement wandered from where the reference puts the object.
      const Eigen::Vector2d drift = query.centroid - p_ref - shift;
      if (drift.norm() <= rp.jump_m) return align_last(query);  // let the drift add up
      ref->latched = true;
    }
    if (a.aligned() && !moved_far && ref->latched) {
      // Latched: the reference position moved by the aligned displacement.
      ShapeAlignmentResult r;
      r.valid = true;
      r.position = p_ref + shift;
      ++reference_corrections_;
      if (usable) return r;
      // The shapes share too little now (the visible part moved on): re-take the reference
      // there, latched.
      take_reference(*ref, stored, query, r.position, true);
      return r;
    }
  }
  // (Re-)take the reference from the measured shape at this cycle's measured position.
  const ShapeAlignmentResult r = align_last(query);
  take_reference(*ref, stored, query, r.valid ? r.position : query.centroid, false);
  return r;
}

void BranchAndBoundAligner::take_reference(Reference& ref, std::span<GridCell> stored,
                                           const ShapeAlignmentQuery& query,
                                           const Eigen::Vector2d& position, bool latched) {
  ++references_taken_;
  if (query.measured_cells.size() > stored.size()) {
    ref.count = 0;
    return;
  }
  std::copy(query.measured_cells.begin(), query.measured_cells.end(), stored.begin());
  ref.count = static_cast<std::uint32_t>(query.measured_cells.size());
  ref.T_odom_ref = query.T_odom_curr;
  ref.odometry_resets = query.odometry_resets;
  const double c = std::cos(query.T_odom_curr.yaw_rad);
  const double s = std::sin(query.T_odom_curr.yaw_rad);
  ref.position_odom = Eigen::Vector2d(query.T_odom_curr.x_m + c * position.x() - s * position.y(),
                                      query.T_odom_curr.y_m + s * position.x() + c * position.y());
  ref.latched = latched;
}

}  // namespace safetrack
