#pragma once
// One fusion cycle as a pure unit: sensor batches in, tracks out. The daemon's fusion thread only
// moves batches from the rings into it and the result out to DDS; everything it decides is here,
// so a test can run the exact cycle the daemon runs.
#include <cstdint>
#include <span>
#include <vector>

#include "safetrack/core/clustering.hpp"
#include "safetrack/core/fusion_grid.hpp"
#include "safetrack/core/pose2d.hpp"
#include "safetrack/core/track_alignment.hpp"
#include "safetrack/core/tracker.hpp"

namespace safetrack {

struct FusionParams {
  GridParams grid;
  ClusteringParams clustering;
  TrackerParams tracking;
  TrackAlignmentParams alignment;
  /// Each sensor's last K batches are fused together, each moved into the current frame by the
  /// odometry since it was taken: the feet of a walking person are seen intermittently, and the
  /// aggregate holds them steady (step 2 of the method).
  int aggregate_scans{2};
  double max_batch_age_s{0.25};  ///< a held batch is fused until it is this old [s]

  /// The baseline of the evaluation: the same pipeline without composite/split hypotheses and
  /// shape alignment.
  static FusionParams baseline() {
    FusionParams p;
    p.tracking.hypotheses.composite_enabled = false;
    p.tracking.hypotheses.split_enabled = false;
    p.alignment.enabled = false;
    return p;
  }
};

struct FusionCycleStats {
  std::uint64_t cycle{0};
  std::uint32_t batches{0};           ///< batches offered this cycle
  std::uint32_t points{0};            ///< points fused this cycle
  std::uint64_t truncated_points{0};  ///< since start: points beyond a sensor's capacity
  std::uint64_t unknown_sensor{0};    ///< since start: batches of a sensor not configured
  std::uint32_t clusters{0};
  std::uint32_t tracks{0};
};

class FusionCycle {
 public:
  /// `max_points_per_sensor[i]`: the most points a batch of sensor i carries.
  /// @note Allocates everything it will ever need here.
  FusionCycle(const FusionParams& params, std::span<const std::size_t> max_points_per_sensor);

  /// Starts a cycle.
  void begin();
  /// Offers one sensor batch (points in the base frame at the batch's stamp). It replaces the
  /// sensor's oldest held batch: each cycle fuses the last aggregate_scans batches of every
  /// sensor, so sensors slower than the fusion rate still contribute every cycle. Points beyond
  /// the sensor's capacity, and batches of unknown sensors, are counted and dropped.
  void add_batch(const BatchHeader& header, std::span<const ObstaclePoint> points);
  /// Moves every held batch into the current base frame (`T_prev_curr`: base motion since the
  /// last cycle), fuses those younger than max_batch_age_s into the grid, clusters, and updates
  /// the tracks (hypotheses, association, Kalman filter, shape alignment, management).
  void finish(MonoTimeNs stamp_ns, const Pose2D& T_prev_curr);
  /// Sensors whose batch was fused in the last cycle (bit i = sensor i).
  std::uint32_t fused_sensor_mask() const { return fused_mask_; }

  std::span<const Track> tracks() const { return tracker_.tracks(); }
  std::span<const GridCell> footprint(const Track& t) const { return tracker_.footprint(t); }
  const FusionGrid& grid() const { return grid_; }
  /// This cycle's occupied cells, for the decision's raw-occupancy backstop (SafetyInput).
  OccupiedCellDiscs occupied_discs() const { return grid_.occupied_discs(); }
  const Clustering& clustering() const { return clustering_; }
  const Tracker& tracker() const { return tracker_; }
  const FusionCycleStats& stats() const { return stats_; }

 private:
  /// One of the last batches of a sensor, and the base motion since its stamp.
  struct HeldBatch {
    std::vector<ObstaclePoint> points;  ///< capacity fixed at construction
    MonoTimeNs stamp_ns{0};
    Pose2D T_curr_batch;  ///< batch frame in the current base frame
    bool valid{false};
  };

  FusionParams params_;
  std::vector<HeldBatch> held_;  ///< aggregate_scans per sensor: sensor i at [i * K, (i + 1) * K)
  std::vector<std::uint32_t> next_slot_;  ///< per sensor: the held batch the next one replaces
  std::vector<ObstaclePoint> scratch_;
  std::uint32_t fused_mask_{0};
  FusionGrid grid_;
  Clustering clustering_;
  Tracker tracker_;
  BranchAndBoundAligner aligner_;
  FusionCycleStats stats_;
};

}  // namespace safetrack
