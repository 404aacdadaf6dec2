#pragma once
// First tracking step: greedy nearest-centroid association of clusters to tracks with an
// alpha-beta filter and ego-motion compensation. It keeps the pipeline real end to end; the full
// method (hypotheses, feature distance, Kalman filter, shape alignment) replaces it.
#include <cstdint>
#include <span>
#include <vector>

#include "safetrack/core/clustering.hpp"
#include "safetrack/core/track.hpp"

namespace safetrack {

struct ClusterTrackerParams {
  int max_tracks{256};            ///< tracks beyond this are counted as overflow
  double gate_m{0.8};             ///< largest centroid distance for an association [m]
  int confirm_hits{3};            ///< consecutive hits to confirm a track
  int delete_after_misses{5};     ///< consecutive misses to delete a track
  double alpha{0.6};              ///< position gain of the alpha-beta filter [1]
  double beta{0.08};              ///< velocity gain of the alpha-beta filter [1]
  double moving_enter_mps{0.30};  ///< speed above which a track becomes moving [m/s]
  double moving_leave_mps{0.15};  ///< speed below which a moving track becomes stationary [m/s]

  template <typename Archive>
  void serialize(Archive& a) {
    a("max_tracks", max_tracks, Bounds{1, 65535}, "most tracks kept; more are counted as overflow");
    a("gate_m", gate_m, Bounds{0.0, 10.0, Bounds::kOpenMin},
      "largest centroid distance for an association [m]");
    a("confirm_hits", confirm_hits, Bounds{1, 100}, "consecutive hits to confirm a track");
    a("delete_after_misses", delete_after_misses, Bounds{1, 1000},
      "consecutive misses after which a track is deleted");
    a("alpha", alpha, Bounds{0.0, 1.0, Bounds::kOpenMin}, "position gain of the alpha-beta filter");
    a("beta", beta, Bounds{0.0, 1.0}, "velocity gain of the alpha-beta filter");
    a("moving_enter_mps", moving_enter_mps, Bounds{0.0, 10.0},
      "speed above which a track is classified as moving [m/s]");
    a("moving_leave_mps", moving_leave_mps, Bounds{0.0, 10.0},
      "speed below which a moving track is classified as stationary [m/s]");
  }
};

struct ClusterTrackerCounters {
  std::uint64_t created{0};
  std::uint64_t deleted{0};
  std::uint64_t overflow{0};        ///< clusters that found no free track slot
  std::uint64_t skipped_stamps{0};  ///< cycles whose stamp did not advance
};

class ClusterTracker {
 public:
  /// @note Allocates once, here; update() never allocates.
  ClusterTracker(const ClusterTrackerParams& params, int max_clusters, int max_cells);

  /// One cycle. `T_prev_curr` is the pose of the current base frame in the previous one (the
  /// robot's motion since the last cycle, from odometry); tracks are moved into the current frame.
  void update(const Clustering& clustering, MonoTimeNs stamp_ns, const Pose2D& T_prev_curr);

  std::span<const Track> tracks() const { return tracks_; }
  /// Cells of a track's footprint this cycle (the associated cluster's cells).
  std::span<const GridCell> footprint(const Track& t) const {
    return std::span<const GridCell>(footprint_cells_)
        .subspan(t.footprint_first, t.footprint_count);
  }
  const ClusterTrackerCounters& counters() const { return counters_; }

 private:
  struct Candidate {
    double distance_sq;
    std::uint32_t track;
    std::uint32_t cluster;
  };

  ClusterTrackerParams params_;
  std::vector<Track> tracks_;
  std::vector<Candidate> candidates_;
  std::vector<std::uint8_t> cluster_taken_;
  std::vector<std::uint8_t> track_taken_;
  std::vector<GridCell> footprint_cells_;
  MonoTimeNs last_stamp_ns_{0};
  std::uint64_t next_id_{1};
  ClusterTrackerCounters counters_;
};

}  // namespace safetrack
