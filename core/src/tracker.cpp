#include "safetrack/core/tracker.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>

#include "safetrack/core/pose2d.hpp"

namespace safetrack {
namespace {

bool finite_pose(const Pose2D& p) {
  return std::isfinite(p.x_m) && std::isfinite(p.y_m) && std::isfinite(p.yaw_rad);
}

std::uint32_t find_root(std::vector<std::uint32_t>& parent, std::uint32_t i) {
  while (parent[i] != i) {
    parent[i] = parent[parent[i]];  // path halving
    i = parent[i];
  }
  return i;
}

}  // namespace

Tracker::Tracker(const TrackerParams& params, int max_clusters, int max_cells,
                 const GridParams& grid)
    : params_(params),
      geometry_(GridGeometry::of(grid)),
      generator_(params.hypotheses, geometry_, max_clusters, params.max_tracks,
                 2 * std::max<std::size_t>(static_cast<std::size_t>(std::max(max_cells, 0)),
                                           geometry_.cell_count())),
      associator_(params.association, max_clusters + params.hypotheses.max_extra_hypotheses,
                  params.max_tracks, max_clusters),
      birth_index_(static_cast<std::size_t>(std::max({max_clusters, params.max_tracks, 0}))),
      scene_(params.scene, geometry_, params.max_tracks) {
  const auto max_t = static_cast<std::size_t>(params.max_tracks);
  const auto max_c = static_cast<std::size_t>(std::max(max_clusters, 0));
  const std::size_t cells = std::max<std::size_t>(static_cast<std::size_t>(std::max(max_cells, 0)),
                                                  geometry_.cell_count());
  // Taken hypotheses and new tracks never share cells, so they fit in `cells`; coasting tracks
  // fill the rest of twice that and are counted when they do not fit.
  tracks_.reserve(max_t);
  internal_.reserve(max_t);
  shape_cells_.reserve(2 * cells);
  next_shape_cells_.reserve(2 * cells);
  predicted_cells_.reserve(2 * cells);
  previous_cells_.reserve(2 * cells);
  cell_mark_.assign(geometry_.cell_count(), 0);
  shapes_.reserve(max_t);
  predictions_.reserve(max_t);
  measurement_cov_.reserve(
      max_c + static_cast<std::size_t>(std::max(params.hypotheses.max_extra_hypotheses, 0)));
  measured_.reserve(max_t);
  birth_candidates_.reserve(max_c);
  birth_positions_.reserve(max_c);
  birth_parent_.reserve(max_c);
  birth_order_.reserve(max_c);
  fragment_owner_.reserve(max_c);
  fragment_pairs_.reserve(max_c);
  small_tracks_.reserve(max_t);
  small_positions_.reserve(max_t);
}

void Tracker::update(const Clustering& clustering, MonoTimeNs stamp_ns, const Pose2D& T_prev_curr,
                     const FusionGrid* grid) {
  // 1. Stamps: never a dt <= 0. The motion of a skipped cycle is applied with the next one. A
  // clock that stays behind (stamps reset) is taken as the new time base after
  // max_skipped_stamps skips, so that tracking never stalls.
  bool resync = false;
  if (have_stamp_ && stamp_ns <= last_stamp_ns_) {
    if (++consecutive_skips_ <= static_cast<std::uint32_t>(params_.max_skipped_stamps)) {
      ++counters_.skipped_stamps;
      pending_motion_ = compose(pending_motion_, T_prev_curr);
      return;
    }
    ++counters_.stamp_resyncs;
    resync = true;
    const MonoTimeNs shift = stamp_ns - last_stamp_ns_;  // <= 0: ages stay as they were
    for (Track& t : tracks_) {
      t.first_seen_ns += shift;
      t.last_seen_ns += shift;
    }
    for (Internal& in : internal_) {
      for (MonoTimeNs& h : in.history_ns) h += shift;
    }
    last_stamp_ns_ = stamp_ns;
  }
  consecutive_skips_ = 0;
  const bool first = !have_stamp_;
  const double dt = first || resync ? 0.0 : 1e-9 * static_cast<double>(stamp_ns - last_stamp_ns_);
  Pose2D motion = compose(pending_motion_, T_prev_curr);
  pending_motion_ = Pose2D{};
  have_stamp_ = true;
  last_stamp_ns_ = stamp_ns;

  // 2. Odometry plausibility.
  const double ego_bound_m = params_.max_ego_speed_mps * dt + params_.ego_margin_m;
  const double ego_bound_rad = params_.max_ego_yaw_rate_radps * dt + params_.ego_margin_rad;
  bool odometry_reset = false;
  if (!finite_pose(motion) || std::hypot(motion.x_m, motion.y_m) > ego_bound_m ||
      std::abs(wrap_angle(motion.yaw_rad)) > ego_bound_rad) {
    if (!first && !tracks_.empty()) {
      odometry_reset = true;
      ++counters_.odometry_resets;
    }
    motion = Pose2D{};
  }

  T_odom_curr_ = compose(T_odom_curr_, motion);
  ++cycles_;

  // 3. Prediction into the current frame.
  predict_tracks(dt, motion, odometry_reset, ego_bound_m);

  // 4. + 5. Hypotheses and association.
  generator_.generate(clustering, shapes_, grid);
  const auto hyps = generator_.hypotheses();
  measurement_cov_.clear();
  for (const Hypothesis& h : hyps) {
    measurement_cov_.push_back(
        cv_measurement_covariance(params_.filter, h.spread, geometry_.resolution_m));
  }
  associator_.associate(hyps, measurement_cov_, generator_.cluster_count(), predictions_,
                        height_sensor_mask_);

  // 6. Fragments and duplicates join measured tracks; then the measurement updates.
  next_shape_cells_.clear();
  measured_.assign(tracks_.size(), 0);
  absorb_fragments(clustering);
  const double c = std::cos(motion.yaw_rad);
  const double s = std::sin(motion.yaw_rad);
  std::size_t extra = 0;  // into fragment_pairs_, sorted by track
  for (std::size_t i = 0; i < tracks_.size(); ++i) {
    const std::int32_t hi = associator_.hypothesis_of_track(i);
    Internal& in = internal_[i];
    if (hi < 0 || in.merged_away) continue;
    Track& t = tracks_[i];
    const Hypothesis& h = hyps[static_cast<std::size_t>(hi)];
    const std::uint32_t previous_first = in.shape_first;  // into shape_cells_
    const std::uint32_t previous_count = in.shape_count;

    // The measured shape: the hypothesis, plus the fragments and duplicates that joined it.
    in.features = h.features;
    write_cells(h.cells, in);
    bool joined = false;
    while (extra < fragment_pairs_.size() && (fragment_pairs_[extra] >> 32) < i) ++extra;
    for (; extra < fragment_pairs_.size() && (fragment_pairs_[extra] >> 32) == i; ++extra) {
      const Hypothesis& f = hyps[static_cast<std::size_t>(fragment_pairs_[extra] & 0xFFFFFFFFU)];
      Internal appended;  // written right after the track's cells: one contiguous shape
      write_cells(f.cells, appended);
      in.shape_count += appended.shape_count;
      in.features.merge(f.features);
      joined = true;
    }
    const auto measured_cells =
        std::span<const GridCell>(next_shape_cells_).subspan(in.shape_first, in.shape_count);
    Eigen::Vector2d z = h.position;
    Eigen::Matrix2d R = measurement_cov_[static_cast<std::size_t>(hi)];
    if (joined && !measured_cells.empty()) {
      Eigen::Matrix2d spread;
      centroid_and_spread(measured_cells, z, spread);
      R = cv_measurement_covariance(params_.filter, spread, geometry_.resolution_m);
    }

    if (aligner_ != nullptr) {
      // The track's last shape, moved by the robot's motion only.
      previous_cells_.clear();
      if (++mark_ == 0) {
        std::fill(cell_mark_.begin(), cell_mark_.end(), 0U);
        mark_ = 1;
      }
      for (std::uint32_t k = 0; k < previous_count; ++k) {
        const GridCell& cell = shape_cells_[previous_first + k];
        const double x = geometry_.center_x(cell.ix) - motion.x_m;
        const double y = geometry_.center_y(cell.iy) - motion.y_m;
        GridCell g;
        if (!geometry_.cell_at(c * x + s * y, -s * x + c * y, g)) continue;
        const std::size_t lin = geometry_.linear(g);
        if (cell_mark_[lin] == mark_ || previous_cells_.size() >= previous_cells_.capacity()) {
          continue;
        }
        cell_mark_[lin] = mark_;
        previous_cells_.push_back(g);
      }
      ShapeAlignmentQuery q;
      q.track_id = t.id;
      q.previous_cells = previous_cells_;
      q.predicted_cells = shapes_[i].cells;
      q.measured_cells = measured_cells;
      q.previous_position = in.previous_position;
      q.predicted_position = in.kf.x.head<2>();
      q.centroid = z;
      q.innovation_covariance = cv_innovation_covariance(in.kf, R);
      q.geometry = geometry_;
      q.dt_s = dt;
      q.cycle = cycles_;
      q.T_odom_curr = T_odom_curr_;
      q.odometry_resets = counters_.odometry_resets;
      const ShapeAlignmentResult r = aligner_->align(q);
      if (r.valid && r.position.allFinite()) {
        z = r.position;
        if (r.variance_m2 > 0.0 && std::isfinite(r.variance_m2)) {
          R = r.variance_m2 * Eigen::Matrix2d::Identity();
        }
        ++counters_.aligned;
      }
    }
    if (cv_update(in.kf, z, R) != KalmanStatus::kOk) {
      ++counters_.filter_resets;
      const Eigen::Vector2d z0 = z.allFinite() ? z : h.position;
      const Eigen::Matrix2d R0 = R.allFinite() ? R : measurement_cov_[static_cast<std::size_t>(hi)];
      in.kf = cv_init(z0, R0, params_.filter.init_velocity_sigma_mps);
      in.reclassify_after_reset = true;
    }
    measured_[i] = 1;
    ++t.hits;
    t.misses = 0;
    if (t.state == TrackState::kCoasting ||
        (t.hits >= static_cast<std::uint32_t>(params_.confirm_hits) &&
         1e-9 * static_cast<double>(stamp_ns - t.first_seen_ns) >= params_.confirm_min_age_s)) {
      t.state = TrackState::kConfirmed;
    }
    t.last_seen_ns = stamp_ns;
    t.sensor_mask = in.features.sensor_mask;
    t.min_z_m = in.features.min_z_m;
    t.max_z_m = in.features.max_z_m;
    t.measured_by = static_cast<std::uint8_t>(static_cast<int>(h.kind) + 1);
    if (h.kind == HypothesisKind::kComposite) ++counters_.composites_taken;
    if (h.kind == HypothesisKind::kSplit) ++counters_.splits_taken;
  }
  for (std::size_t i = 0; i < tracks_.size(); ++i) {
    if (internal_[i].merged_away) measured_[i] = 1;  // consumed by its older duplicate
  }

  // 7. Management: misses, deletion (order kept), new tracks.
  for (std::size_t i = 0; i < tracks_.size(); ++i) {
    if (measured_[i]) continue;
    Track& t = tracks_[i];
    t.hits = 0;
    ++t.misses;
    if (t.state == TrackState::kConfirmed) t.state = TrackState::kCoasting;
    t.sensor_mask = 0;
    t.measured_by = 0;
  }
  const auto coast_max_ns = static_cast<MonoTimeNs>(params_.coast_max_s * 1e9);
  const double max_var = params_.max_position_sigma_m * params_.max_position_sigma_m;
  std::size_t w = 0;
  for (std::size_t i = 0; i < tracks_.size(); ++i) {
    const Track& t = tracks_[i];
    const Internal& in = internal_[i];
    bool remove = in.merged_away;
    if (remove) {
      // joined an older track this cycle (counted as duplicates_merged)
    } else if (t.state == TrackState::kTentative) {
      remove = t.misses >= static_cast<std::uint32_t>(params_.tentative_max_misses);
    } else if (t.state == TrackState::kCoasting) {
      GridCell inside;
      remove = stamp_ns - t.last_seen_ns > coast_max_ns ||
               largest_eigenvalue(in.kf.P.topLeftCorner<2, 2>()) > max_var ||
               !geometry_.cell_at(in.kf.x(0), in.kf.x(1), inside);
    }
    if (remove) {
      ++counters_.deleted;
      continue;
    }
    if (w != i) {
      tracks_[w] = tracks_[i];
      internal_[w] = internal_[i];
      measured_[w] = measured_[i];
    }
    ++w;
  }
  tracks_.resize(w);  // shrinking: no allocation
  internal_.resize(w);
  measured_.resize(w);

  start_tracks(clustering, stamp_ns);

  // Coasting tracks keep their predicted shape, after all measured shapes.
  for (std::size_t i = 0; i < tracks_.size(); ++i) {
    if (measured_[i]) continue;  // measured or started this cycle: written already
    Internal& in = internal_[i];
    write_cells(
        std::span<const GridCell>(predicted_cells_).subspan(in.predicted_first, in.predicted_count),
        in);
  }
  shape_cells_.swap(next_shape_cells_);

  // 8. Output and classification.
  for (std::size_t i = 0; i < tracks_.size(); ++i) {
    Track& t = tracks_[i];
    Internal& in = internal_[i];
    t.x_m = in.kf.x(0);
    t.y_m = in.kf.x(1);
    t.vx_mps = in.kf.x(2);
    t.vy_mps = in.kf.x(3);
    for (int r = 0; r < 4; ++r) {
      for (int k = 0; k < 4; ++k) t.covariance[static_cast<std::size_t>(4 * r + k)] = in.kf.P(r, k);
    }
    t.footprint_first = in.shape_first;
    t.footprint_count = in.shape_count;
    classify(t, in, stamp_ns);
  }
  // 9. Scene flags (never read by the safety decision).
  scene_.update(tracks_, shape_cells_, clustering.cells(), stamp_ns, motion, odometry_reset);

  const HypothesisCounters& hc = generator_.counters();
  counters_.hypothesis_overflow = hc.overflow;
  counters_.cluster_overflow = hc.cluster_overflow;
  counters_.overlap_overflow = hc.overlap_overflow;
  counters_.composites = hc.composites;
  counters_.split_parts = hc.split_parts;
  counters_.candidate_overflow = associator_.counters().candidate_overflow;
}

void Tracker::predict_tracks(double dt_s, const Pose2D& motion, bool odometry_reset,
                             double ego_bound_m) {
  const double c = std::cos(motion.yaw_rad);
  const double s = std::sin(motion.yaw_rad);
  Eigen::Matrix2d Rt;
  Rt << c, s, -s, c;
  const Eigen::Vector2d t_motion(motion.x_m, motion.y_m);
  const double half_diagonal = std::sqrt(0.5) * geometry_.resolution_m;
  predicted_cells_.clear();
  shapes_.clear();
  predictions_.clear();
  for (std::size_t i = 0; i < internal_.size(); ++i) {
    Internal& in = internal_[i];
    const Eigen::Vector2d p_prev = in.kf.x.head<2>();
    if (dt_s > 0.0) {
      // A coasting track is predicted with constant velocity if it moves, or if its velocity is
      // a walk that is still well determined (converged, faster than moving_enter_mps: a person
      // whose moving evidence is not complete yet, just born or just out of a composite; the
      // flag is last cycle's, and coasting grows the velocity uncertainty until it is not
      // converged any more); held in place otherwise (its velocity uncertainty, unconverged or
      // the filter's steady state, is not integrated into its position while nobody measures
      // it; the decision's human speed floor covers an obstacle that starts to walk). A measured
      // track is always predicted with constant velocity: its measurements tell.
      const Track& t = tracks_[i];
      const bool standing = t.state == TrackState::kCoasting && !predicts_on_velocity(t, in.kf);
      const KalmanStatus st = standing
                                  ? cv_predict_standing(in.kf, dt_s, params_.filter.accel_psd_m2ps3)
                                  : cv_predict(in.kf, dt_s, params_.filter.accel_psd_m2ps3);
      if (st == KalmanStatus::kNotFinite) {
        ++counters_.filter_resets;
        const Eigen::Matrix2d R = cv_measurement_covariance(params_.filter, Eigen::Matrix2d::Zero(),
                                                            geometry_.resolution_m);
        in.kf = cv_init(p_prev.allFinite() ? p_prev : Eigen::Vector2d::Zero(), R,
                        params_.filter.init_velocity_sigma_mps);
        in.reclassify_after_reset = true;
      }
    }
    const Eigen::Vector2d displacement = in.kf.x.head<2>() - p_prev;  // previous frame
    cv_ego_motion(in.kf, motion);
    in.previous_position = Rt * (p_prev - t_motion);
    for (std::uint32_t k = 0; k < in.history_count; ++k) {
      in.history[k] = Rt * (in.history[k] - t_motion);  // world-fixed points
    }
    if (odometry_reset) {
      // The robot's motion is unknown: the velocity is, too; the position is off by at most the
      // largest plausible motion.
      in.kf.x.tail<2>().setZero();
      in.kf.P.topRightCorner<2, 2>().setZero();
      in.kf.P.bottomLeftCorner<2, 2>().setZero();
      const double v = params_.filter.init_velocity_sigma_mps;
      in.kf.P.bottomRightCorner<2, 2>() = v * v * Eigen::Matrix2d::Identity();
      in.kf.P.topLeftCorner<2, 2>() += ego_bound_m * ego_bound_m * Eigen::Matrix2d::Identity();
      in.reclassify_after_reset = true;
      in.history_count = 0;  // where the past positions lie now is unknown
      in.history_next = 0;
    }

    // The shape: last cells moved by the predicted displacement, then into the current frame.
    ++mark_;
    if (mark_ == 0) {
      std::fill(cell_mark_.begin(), cell_mark_.end(), 0U);
      mark_ = 1;
    }
    in.predicted_first = static_cast<std::uint32_t>(predicted_cells_.size());
    const Eigen::Vector2d p = in.kf.x.head<2>();
    double extent_sq = 0.0;
    for (std::uint32_t k = 0; k < in.shape_count; ++k) {
      const GridCell& cell = shape_cells_[in.shape_first + k];
      const double x = geometry_.center_x(cell.ix) + displacement.x() - motion.x_m;
      const double y = geometry_.center_y(cell.iy) + displacement.y() - motion.y_m;
      GridCell g;
      if (!geometry_.cell_at(c * x + s * y, -s * x + c * y, g)) continue;
      const std::size_t lin = geometry_.linear(g);
      if (cell_mark_[lin] == mark_ || predicted_cells_.size() >= predicted_cells_.capacity()) {
        continue;
      }
      cell_mark_[lin] = mark_;
      predicted_cells_.push_back(g);
      const double ex = geometry_.center_x(g.ix) - p.x();
      const double ey = geometry_.center_y(g.iy) - p.y();
      extent_sq = std::max(extent_sq, ex * ex + ey * ey);
    }
    in.predicted_count = static_cast<std::uint32_t>(predicted_cells_.size()) - in.predicted_first;
    TrackShape shape;
    shape.cells =
        std::span<const GridCell>(predicted_cells_).subspan(in.predicted_first, in.predicted_count);
    shape.x_m = p.x();
    shape.y_m = p.y();
    shape.may_split = tracks_[i].state != TrackState::kTentative;
    shapes_.push_back(shape);
    TrackPrediction pred;
    pred.position = p;
    pred.covariance = in.kf.P.topLeftCorner<2, 2>();
    pred.features = in.features;
    pred.extent_m = std::sqrt(extent_sq) + half_diagonal;
    predictions_.push_back(pred);
  }
}

void Tracker::write_cells(std::span<const GridCell> cells, Internal& in) {
  const std::size_t room = next_shape_cells_.capacity() - next_shape_cells_.size();
  const std::size_t n = std::min(cells.size(), room);
  if (n < cells.size()) ++counters_.shape_overflow;
  in.shape_first = static_cast<std::uint32_t>(next_shape_cells_.size());
  in.shape_count = static_cast<std::uint32_t>(n);
  next_shape_cells_.insert(next_shape_cells_.end(), cells.begin(),
                           cells.begin() + static_cast<std::ptrdiff_t>(n));
}

void Tracker::absorb_fragments(const Clustering& clustering) {
  const auto hyps = generator_.hypotheses();
  const auto clusters = clustering.clusters();
  const std::size_t n_clusters = generator_.cluster_count();
  fragment_owner_.assign(n_clusters, -1);
  fragment_pairs_.clear();
  if (!(params_.fragment_gap_m > 0.0) && params_.duplicate_merge_cycles <= 0) return;
  const auto small = static_cast<std::uint32_t>(params_.fragment_max_cells);
  // Small measured objects, and the largest extent among them.
  small_tracks_.clear();
  small_positions_.clear();
  double max_extent = 0.0;
  for (std::uint32_t ti = 0; ti < tracks_.size(); ++ti) {
    const std::int32_t hi = associator_.hypothesis_of_track(ti);
    if (hi < 0 || hyps[static_cast<std::size_t>(hi)].cells.size() > small) {
      internal_[ti].duplicate_partner = 0;  // "side by side" counts consecutive cycles only
      internal_[ti].duplicate_cycles = 0;
      continue;
    }
    const Hypothesis& h = hyps[static_cast<std::size_t>(hi)];
    small_tracks_.push_back(ti);
    small_positions_.push_back(h.position);
    max_extent = std::max(max_extent, extent_of(h.cells, h.position));
  }
  if (small_tracks_.empty() || !birth_index_.build(small_positions_)) return;
  const double gap_sq = params_.fragment_gap_m * params_.fragment_gap_m;
  auto gap_between = [&](std::span<const GridCell> a, std::span<const GridCell> b) {
    double best = std::numeric_limits<double>::infinity();
    for (const GridCell& ca : a) {
      for (const GridCell& cb : b) {
        const double dx = (ca.ix - cb.ix) * geometry_.resolution_m;
        const double dy = (ca.iy - cb.iy) * geometry_.resolution_m;
        best = std::min(best, dx * dx + dy * dy);
      }
    }
    return best;  // squared [m^2]
  };
  auto hypothesis_of = [&](std::uint32_t ti) -> const Hypothesis& {
    return hyps[static_cast<std::size_t>(associator_.hypothesis_of_track(ti))];
  };

  // Duplicates: two small tracks, measured side by side with similar velocities for
  // duplicate_merge_cycles cycles, moving or standing, are one object (the two legs of a
  // person); the younger one joins the older one.
  if (params_.duplicate_merge_cycles > 0) {
    const double max_dv = params_.duplicate_max_speed_difference_mps;
    const double radius = params_.duplicate_radius_m;
    for (std::uint32_t k = 0; k < small_tracks_.size(); ++k) {
      const std::uint32_t ti = small_tracks_[k];
      Internal& in = internal_[ti];
      const Eigen::Vector2d p = in.kf.x.head<2>();
      double best_d = radius;
      std::int32_t best = -1;
      {
        birth_index_.radius_search(p.x(), p.y(), radius + 2.0 * max_extent, [&](std::uint32_t j) {
          const std::uint32_t tj = small_tracks_[j];
          if (tj == ti) return;
          const Internal& other = internal_[tj];
          if ((other.kf.x.tail<2>() - in.kf.x.tail<2>()).norm() > max_dv) return;
          const double d = (other.kf.x.head<2>() - p).norm();
          if (d < best_d || (d == best_d && best >= 0 && static_cast<std::int32_t>(tj) < best)) {
            best_d = d;
            best = static_cast<std::int32_t>(tj);
          }
        });
      }
      if (best < 0) {
        in.duplicate_partner = 0;
        in.duplicate_cycles = 0;
        continue;
      }
      const std::uint64_t partner = tracks_[static_cast<std::size_t>(best)].id;
      in.duplicate_cycles = in.duplicate_partner == partner ? in.duplicate_cycles + 1 : 1;
      in.duplicate_partner = partner;
    }
    for (const std::uint32_t ti : small_tracks_) {
      Internal& in = internal_[ti];
      if (in.duplicate_partner == 0 || in.duplicate_partner > tracks_[ti].id ||
          in.duplicate_cycles < static_cast<std::uint32_t>(params_.duplicate_merge_cycles)) {
        continue;  // only the younger of a pair joins the older
      }
      for (const std::uint32_t tj : small_tracks_) {
        if (tracks_[tj].id != in.duplicate_partner) continue;
        if (internal_[tj].merged_away) break;
        // The older track takes the cell-weighted mean state of both; the shift of its
        // position adds to its position covariance.
        Internal& older = internal_[tj];
        const double wo = static_cast<double>(hypothesis_of(tj).cells.size());
        const double wy = static_cast<double>(hypothesis_of(ti).cells.size());
        const CvVector mean = (wo * older.kf.x + wy * in.kf.x) / (wo + wy);
        const Eigen::Vector2d shift = mean.head<2>() - older.kf.x.head<2>();
        older.kf.x = mean;
        older.kf.P.topLeftCorner<2, 2>() += shift * shift.transpose();
        in.merged_away = true;
        fragment_pairs_.push_back((static_cast<std::uint64_t>(tj) << 32) |
                                  static_cast<std::uint32_t>(associator_.hypothesis_of_track(ti)));
        ++counters_.duplicates_merged;
        break;
      }
    }
  }

  // Fragments: unexplained small clusters near a small measured object.
  if (!(params_.fragment_gap_m > 0.0)) {
    std::sort(fragment_pairs_.begin(), fragment_pairs_.end());
    return;
  }
  for (std::uint32_t ci = 0; ci < n_clusters; ++ci) {
    if (associator_.cluster_used(ci) || clusters[ci].cell_count > small) continue;
    const Hypothesis& u = hyps[ci];
    const double radius = params_.fragment_gap_m + extent_of(u.cells, u.position) + max_extent;
    double best_sq = gap_sq;
    std::int32_t best = -1;
    birth_index_.radius_search(u.position.x(), u.position.y(), radius, [&](std::uint32_t k) {
      const std::uint32_t ti = small_tracks_[k];
      if (internal_[ti].merged_away) return;
      const double d2 = gap_between(u.cells, hypothesis_of(ti).cells);
      if (d2 <= best_sq && (d2 < best_sq || best < 0 || static_cast<std::int32_t>(ti) < best)) {
        best_sq = d2;
        best = static_cast<std::int32_t>(ti);
      }
    });
    if (best < 0) continue;
    fragment_owner_[ci] = best;
    fragment_pairs_.push_back((static_cast<std::uint64_t>(best) << 32) | ci);
    ++counters_.fragments_absorbed;
  }
  std::sort(fragment_pairs_.begin(), fragment_pairs_.end());
}

double Tracker::extent_of(std::span<const GridCell> cells, const Eigen::Vector2d& centre) const {
  double e2 = 0.0;
  for (const GridCell& c : cells) {
    const double dx = geometry_.center_x(c.ix) - centre.x();
    const double dy = geometry_.center_y(c.iy) - centre.y();
    e2 = std::max(e2, dx * dx + dy * dy);
  }
  return std::sqrt(e2) + std::sqrt(0.5) * geometry_.resolution_m;
}

void Tracker::start_tracks(const Clustering& clustering, MonoTimeNs stamp_ns) {
  const auto hyps = generator_.hypotheses();
  const auto clusters = clustering.clusters();
  const std::size_t n_clusters = generator_.cluster_count();

  // Unexplained split parts of clusters that fed a track: the rest of a split object.
  for (std::size_t hi = n_clusters; hi < hyps.size(); ++hi) {
    const Hypothesis& h = hyps[hi];
    if (h.kind != HypothesisKind::kSplit || !associator_.available(h) ||
        !associator_.cluster_used(h.members[0])) {
      continue;
    }
    if (tracks_.size() >= static_cast<std::size_t>(params_.max_tracks)) {
      ++counters_.overflow;
      continue;
    }
    const std::uint32_t first = static_cast<std::uint32_t>(next_shape_cells_.size());
    Internal scratch;
    write_cells(h.cells, scratch);
    start_track(std::span<const GridCell>(next_shape_cells_).subspan(first, scratch.shape_count),
                h.features, stamp_ns, static_cast<std::uint8_t>(HypothesisKind::kSplit) + 1);
  }

  // Unexplained clusters; small ones close together start one track.
  birth_candidates_.clear();
  birth_positions_.clear();
  for (std::uint32_t ci = 0; ci < n_clusters; ++ci) {
    if (associator_.cluster_used(ci) || fragment_owner_[ci] >= 0) continue;
    birth_candidates_.push_back(ci);
    birth_positions_.push_back(hyps[ci].position);
  }
  birth_parent_.resize(birth_candidates_.size());  // within capacity
  for (std::uint32_t k = 0; k < birth_parent_.size(); ++k) birth_parent_[k] = k;
  const auto small = static_cast<std::uint32_t>(params_.fragment_max_cells);
  if (params_.birth_group_radius_m > 0.0 && birth_candidates_.size() > 1 &&
      birth_index_.build(birth_positions_)) {
    for (std::uint32_t k = 0; k < birth_candidates_.size(); ++k) {
      if (clusters[birth_candidates_[k]].cell_count > small) continue;
      birth_index_.radius_search(birth_positions_[k].x(), birth_positions_[k].y(),
                                 params_.birth_group_radius_m, [&](std::uint32_t j) {
                                   if (j == k || clusters[birth_candidates_[j]].cell_count > small)
                                     return;
                                   const std::uint32_t a = find_root(birth_parent_, k);
                                   const std::uint32_t b = find_root(birth_parent_, j);
                                   if (a != b) birth_parent_[std::max(a, b)] = std::min(a, b);
                                 });
    }
  }
  birth_order_.clear();
  for (std::uint32_t k = 0; k < birth_candidates_.size(); ++k) {
    birth_order_.push_back((static_cast<std::uint64_t>(find_root(birth_parent_, k)) << 32) | k);
  }
  std::sort(birth_order_.begin(), birth_order_.end());
  for (std::size_t i = 0; i < birth_order_.size();) {
    const auto root = static_cast<std::uint32_t>(birth_order_[i] >> 32);
    std::size_t j = i;
    while (j < birth_order_.size() && static_cast<std::uint32_t>(birth_order_[j] >> 32) == root) {
      ++j;
    }
    if (tracks_.size() >= static_cast<std::size_t>(params_.max_tracks)) {
      counters_.overflow += 1;
      i = j;
      continue;
    }
    const auto first = static_cast<std::uint32_t>(next_shape_cells_.size());
    ObjectFeatures f;
    for (std::size_t k = i; k < j; ++k) {
      const auto cand = static_cast<std::uint32_t>(birth_order_[k] & 0xFFFFFFFFU);
      const Hypothesis& h = hyps[birth_candidates_[cand]];
      Internal scratch;
      write_cells(h.cells, scratch);
      f.merge(h.features);
    }
    const auto count = static_cast<std::uint32_t>(next_shape_cells_.size()) - first;
    start_track(std::span<const GridCell>(next_shape_cells_).subspan(first, count), f, stamp_ns,
                static_cast<std::uint8_t>(j - i > 1 ? HypothesisKind::kComposite
                                                    : HypothesisKind::kCluster) +
                    1);
    i = j;
  }
}

void Tracker::start_track(std::span<const GridCell> cells, const ObjectFeatures& features,
                          MonoTimeNs stamp_ns, std::uint8_t measured_by) {
  if (cells.empty()) return;
  Eigen::Vector2d mean;
  Eigen::Matrix2d spread;
  centroid_and_spread(cells, mean, spread);
  Internal in;
  in.kf = cv_init(mean, cv_measurement_covariance(params_.filter, spread, geometry_.resolution_m),
                  params_.filter.init_velocity_sigma_mps);
  in.features = features;
  in.shape_first = static_cast<std::uint32_t>(cells.data() - next_shape_cells_.data());
  in.shape_count = static_cast<std::uint32_t>(cells.size());
  in.previous_position = mean;
  Track t;
  t.id = next_id_++;
  t.state = params_.confirm_hits <= 1 && !(params_.confirm_min_age_s > 0.0)
                ? TrackState::kConfirmed
                : TrackState::kTentative;
  t.first_seen_ns = stamp_ns;
  t.last_seen_ns = stamp_ns;
  t.hits = 1;
  t.sensor_mask = features.sensor_mask;
  t.min_z_m = features.min_z_m;
  t.max_z_m = features.max_z_m;
  t.measured_by = measured_by;
  tracks_.push_back(t);
  internal_.push_back(in);
  measured_.push_back(1);
  ++counters_.created;
}

Eigen::Vector2d Tracker::record_and_displacement(Internal& in, MonoTimeNs stamp_ns) const {
  const Eigen::Vector2d p = in.kf.x.head<2>();
  const auto window_ns = static_cast<MonoTimeNs>(params_.moving_window_s * 1e9);
  const MonoTimeNs spacing = window_ns / static_cast<MonoTimeNs>(kHistory - 2);
  const std::uint32_t newest = (in.history_next + kHistory - 1) % kHistory;
  if (in.history_count == 0 || stamp_ns - in.history_ns[newest] >= spacing) {
    in.history[in.history_next] = p;
    in.history_ns[in.history_next] = stamp_ns;
    in.history_next = static_cast<std::uint32_t>((in.history_next + 1) % kHistory);
    in.history_count = std::min<std::uint32_t>(in.history_count + 1, kHistory);
  }
  // The anchor: the newest sample at least window_ns old, else the oldest one.
  std::uint32_t anchor = (in.history_next + kHistory - in.history_count) % kHistory;
  for (std::uint32_t k = 1; k <= in.history_count; ++k) {
    const std::uint32_t j = (in.history_next + kHistory - k) % kHistory;
    if (stamp_ns - in.history_ns[j] >= window_ns) {
      anchor = j;
      break;
    }
  }
  return p - in.history[anchor];
}

void Tracker::classify(Track& t, Internal& in, MonoTimeNs stamp_ns) const {
  const bool evidence = params_.moving_min_displacement_m > 0.0;
  Eigen::Vector2d moved =
      evidence ? record_and_displacement(in, stamp_ns) : Eigen::Vector2d::Zero();
  const Eigen::Matrix2d Pvv = in.kf.P.bottomRightCorner<2, 2>();
  const double sigma_max = std::sqrt(std::max(largest_eigenvalue(Pvv), 0.0));
  t.velocity_converged = sigma_max <= params_.velocity_converged_sigma_mps;
  if (in.reclassify_after_reset) {
    if (!t.velocity_converged) return;  // keep the classification until the velocity is known
    in.reclassify_after_reset = false;
  }
  Eigen::Vector2d v = in.kf.x.tail<2>();
  // A long straight edge (a wall seen over a stretch) shows no motion along itself: as the
  // robot passes, the visible part grows at one end and shrinks at the other, and the shape's
  // position slides along it. Only the motion across the edge is evidence.
  if (params_.straight_edge_sigma_m > 0.0 && t.footprint_count > 2) {
    Eigen::Vector2d mean;
    Eigen::Matrix2d spread;
    centroid_and_spread(
        std::span<const GridCell>(shape_cells_).subspan(t.footprint_first, t.footprint_count), mean,
        spread);
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> axes(spread);
    const double along = axes.eigenvalues()(1);
    const double across = std::max(axes.eigenvalues()(0), 0.0);
    if (along > params_.straight_edge_sigma_m * params_.straight_edge_sigma_m &&
        along > kStraightEdgeRatio * kStraightEdgeRatio * across) {
      const Eigen::Vector2d n = axes.eigenvectors().col(0);  // across the edge
      v = v.dot(n) * n;
      moved = moved.dot(n) * n;
    }
  }
  const double displacement = moved.norm();
  const double speed = v.norm();
  const double speed_sigma =
      speed > 1e-9 ? std::sqrt(std::max(v.dot(Pvv * v), 0.0)) / speed : sigma_max;
  if (!t.is_moving) {
    if (t.velocity_converged && speed > params_.moving_enter_mps &&
        speed > params_.moving_sigma_factor * speed_sigma &&
        (!evidence || (t.measured_by != 0 && displacement >= params_.moving_min_displacement_m))) {
      t.is_moving = true;
    }
  } else if (speed < params_.moving_leave_mps) {
    t.is_moving = false;
  }
}

void Tracker::centroid_and_spread(std::span<const GridCell> cells, Eigen::Vector2d& mean,
                                  Eigen::Matrix2d& spread) const {
  geometry_.centroid_and_spread(cells, mean, spread);
}

}  // namespace safetrack
