#include "safetrack/core/cluster_tracker.hpp"

#include <algorithm>
#include <cmath>

namespace safetrack {
namespace {

/// Nominal covariance for the alpha-beta step: it has no real estimate, so it reports the
/// steady-state spread it was tuned for, larger while a track is young or coasting.
void set_nominal_covariance(Track& t) {
  const double scale = 1.0 + t.misses + (t.hits < 3 ? 3.0 - t.hits : 0.0);
  t.covariance = {};
  t.covariance[0] = t.covariance[5] = 0.01 * scale;    // (0.1 m)^2
  t.covariance[10] = t.covariance[15] = 0.25 * scale;  // (0.5 m/s)^2
}

}  // namespace

ClusterTracker::ClusterTracker(const ClusterTrackerParams& params, int max_clusters, int max_cells)
    : params_(params) {
  const auto max_t = static_cast<std::size_t>(params.max_tracks);
  const auto max_c = static_cast<std::size_t>(max_clusters);
  tracks_.reserve(max_t);
  candidates_.reserve(max_t * max_c);
  cluster_taken_.reserve(max_c);
  track_taken_.reserve(max_t);
  footprint_cells_.reserve(static_cast<std::size_t>(max_cells));
}

void ClusterTracker::update(const Clustering& clustering, MonoTimeNs stamp_ns,
                            const Pose2D& T_prev_curr) {
  if (last_stamp_ns_ != 0 && stamp_ns <= last_stamp_ns_) {
    ++counters_.skipped_stamps;  // never a zero or negative dt
    return;
  }
  const double dt =
      last_stamp_ns_ == 0 ? 0.0 : 1e-9 * static_cast<double>(stamp_ns - last_stamp_ns_);
  last_stamp_ns_ = stamp_ns;

  // Move every track into the current base frame, then predict it forward.
  const double c = std::cos(T_prev_curr.yaw_rad);
  const double s = std::sin(T_prev_curr.yaw_rad);
  for (Track& t : tracks_) {
    const double px = t.x_m + t.vx_mps * dt - T_prev_curr.x_m;
    const double py = t.y_m + t.vy_mps * dt - T_prev_curr.y_m;
    t.x_m = c * px + s * py;
    t.y_m = -s * px + c * py;
    const double vx = t.vx_mps;
    t.vx_mps = c * vx + s * t.vy_mps;
    t.vy_mps = -s * vx + c * t.vy_mps;
    t.footprint_count = 0;
    t.sensor_mask = 0;
  }

  const auto clusters = clustering.clusters();
  const double gate_sq = params_.gate_m * params_.gate_m;
  candidates_.clear();
  for (std::uint32_t ti = 0; ti < tracks_.size(); ++ti) {
    for (std::uint32_t ci = 0; ci < clusters.size(); ++ci) {
      const double dx = clusters[ci].centroid_x_m - tracks_[ti].x_m;
      const double dy = clusters[ci].centroid_y_m - tracks_[ti].y_m;
      const double d2 = dx * dx + dy * dy;
      if (d2 <= gate_sq && candidates_.size() < candidates_.capacity()) {
        candidates_.push_back(Candidate{d2, ti, ci});
      }
    }
  }
  std::sort(candidates_.begin(), candidates_.end(),
            [](const Candidate& a, const Candidate& b) { return a.distance_sq < b.distance_sq; });

  cluster_taken_.assign(clusters.size(), 0);
  track_taken_.assign(tracks_.size(), 0);
  footprint_cells_.clear();
  auto attach_footprint = [&](Track& t, const Cluster& cl) {
    const auto cells = clustering.cells_of(cl);
    t.footprint_first = static_cast<std::uint32_t>(footprint_cells_.size());
    t.footprint_count = static_cast<std::uint32_t>(cells.size());
    footprint_cells_.insert(footprint_cells_.end(), cells.begin(), cells.end());
    t.min_z_m = cl.min_z_m;
    t.max_z_m = cl.max_z_m;
    t.sensor_mask = cl.sensor_mask;
    t.last_seen_ns = stamp_ns;
  };

  for (const Candidate& cand : candidates_) {
    if (track_taken_[cand.track] || cluster_taken_[cand.cluster]) continue;
    track_taken_[cand.track] = 1;
    cluster_taken_[cand.cluster] = 1;
    Track& t = tracks_[cand.track];
    const Cluster& cl = clusters[cand.cluster];
    const double rx = cl.centroid_x_m - t.x_m;
    const double ry = cl.centroid_y_m - t.y_m;
    t.x_m += params_.alpha * rx;
    t.y_m += params_.alpha * ry;
    if (dt > 0.0) {
      t.vx_mps += params_.beta * rx / dt;
      t.vy_mps += params_.beta * ry / dt;
    }
    ++t.hits;
    t.misses = 0;
    if (t.hits >= static_cast<std::uint32_t>(params_.confirm_hits))
      t.state = TrackState::kConfirmed;
    attach_footprint(t, cl);
  }

  // Unmatched tracks coast; tracks missed too often are deleted (order kept, no allocation).
  for (std::uint32_t ti = 0; ti < track_taken_.size(); ++ti) {
    Track& t = tracks_[ti];
    if (track_taken_[ti]) continue;
    t.hits = 0;
    ++t.misses;
    if (t.state == TrackState::kConfirmed) t.state = TrackState::kCoasting;
  }
  const auto before = tracks_.size();
  std::erase_if(tracks_, [&](const Track& t) {
    return t.misses >= static_cast<std::uint32_t>(params_.delete_after_misses) ||
           (t.state == TrackState::kTentative && t.misses > 0);
  });
  counters_.deleted += before - tracks_.size();

  // Unmatched clusters start tentative tracks.
  for (std::uint32_t ci = 0; ci < clusters.size(); ++ci) {
    if (ci < cluster_taken_.size() && cluster_taken_[ci]) continue;
    if (tracks_.size() >= static_cast<std::size_t>(params_.max_tracks)) {
      ++counters_.overflow;
      continue;
    }
    Track t;
    t.id = next_id_++;
    t.x_m = clusters[ci].centroid_x_m;
    t.y_m = clusters[ci].centroid_y_m;
    t.first_seen_ns = stamp_ns;
    t.hits = 1;
    if (params_.confirm_hits <= 1) t.state = TrackState::kConfirmed;
    attach_footprint(t, clusters[ci]);
    tracks_.push_back(t);
    ++counters_.created;
  }

  for (Track& t : tracks_) {
    const double speed = std::hypot(t.vx_mps, t.vy_mps);
    if (!t.is_moving && speed > params_.moving_enter_mps) t.is_moving = true;
    if (t.is_moving && speed < params_.moving_leave_mps) t.is_moving = false;
    set_nominal_covariance(t);
  }
}

}  // namespace safetrack
