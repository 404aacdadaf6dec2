#pragma once
// One fusion cycle as a pure unit: sensor batches in, tracks out. The daemon's fusion thread only
// moves batches from the rings into it and the result out to DDS; everything it decides is here,
// so a test (or safetrack-replay) can run the exact cycle the daemon runs.
//
// Use, once per fusion cycle:
//   cycle.begin();
//   cycle.add_batch(header, points);   // every batch taken from the sensors since the last cycle
//   cycle.finish(stamp_ns, odometry);  // odometry: a PoseHistory of T_odom_base samples
//   cycle.tracks()                     // the tracks at output_stamp_ns()
// A caller without odometry passes an empty PoseHistory (the robot stands); one that only knows
// the motion since the last cycle calls finish(stamp_ns, T_prev_curr). Stamps must not go back
// by more than max_batch_age_s (such batches are never fused): a caller whose clock restarts
// (a replayed recording played again) starts a new FusionCycle.
//
// Measurement time. Every batch updates the tracks at its own acquisition time
// (BatchHeader::stamp_ns), in time order across sensors:
//   - finish() sorts the batches added since the last finish() by stamp and runs one tracker
//     update per distinct stamp (batches with the same stamp share one update). The grid of the
//     update at stamp s holds every sensor's newest aggregate_scans batches taken at or before s
//     (so: that batch, its sensor's previous ones and the other sensors' latest), each no older
//     than max_batch_age_s at s, each moved by odometry into the base frame at s
//     (T_s_b = T_odom_s^-1 T_odom_b, poses from PoseHistory::pose_at): no batch is fused as if it
//     were taken later than it was, and none taken after s is fused into s.
//   - The robot motion given to the tracker is the odometry motion between the two updates'
//     stamps.
//   - A late batch (stamp at or before the tracker's last update: it arrived after a newer batch
//     of another sensor was used) cannot update the past: it is not an update of its own; it stays
//     held and is fused into later updates' grids, placed by odometry at its own stamp (counted,
//     FusionCycleStats::late_batches); one more than max_batch_age_s behind the last update is
//     never fused (the daemon's clock is monotonic and refuses stamps ahead of it: stamps that
//     went back are a sensor whose data is too old, which the safety policy judges stale).
//   - A cycle without a new batch (the fallback deadline) runs no tracker update: held batches
//     are never used again as if they were current.
//   - More than kPendingSlots batches of one sensor between two finish() calls: the oldest
//     pending one is replaced before it could update (counted, superseded_batches).
// Output. The tracks (tracks(), footprint()) and the occupied cells (occupied_discs()) are
// predicted to output_stamp_ns() = max(stamp_ns, last update's stamp), in the base frame at that
// stamp: from the last update's filter state, constant velocity for a moving track or one whose
// velocity is a converged walk, held in place (P + Q) otherwise (the rule the tracker uses for
// coasting and the Predictor for the horizon), then moved by the robot's odometry motion since
// the last update. A track not measured for tracking.coast_max_s at the output stamp is not
// output (the tracker would have deleted it). The occupied cells are the last update's grid moved
// by that robot motion, empty once the last update is max_batch_age_s old.
// tracker(), clustering() and grid() are the state of the last update (at update_stamp_ns()).
#include <cstdint>
#include <span>
#include <vector>

#include "safetrack/core/clustering.hpp"
#include "safetrack/core/fusion_grid.hpp"
#include "safetrack/core/pose2d.hpp"
#include "safetrack/core/pose_history.hpp"
#include "safetrack/core/track_alignment.hpp"
#include "safetrack/core/tracker.hpp"

namespace safetrack {

struct FusionParams {
  GridParams grid;
  ClusteringParams clustering;
  TrackerParams tracking;
  TrackAlignmentParams alignment;
  /// Each update fuses every sensor's last K batches, each moved into the frame of the update's
  /// stamp by the odometry since it was taken (step 2 of the method): more scans of a static
  /// object give it a steadier shape (two 15 Hz lidars in the simulator: with only the newest
  /// scan of each, static objects were classified moving in 113 frames of walk_around).
  int aggregate_scans{2};
  /// ... but a sensor's older batches only while at most this much older than its newest: an
  /// older scan of a walking person lies where the person was (1.6 m/s: 0.16 m per 0.1 s). On
  /// the real leg_tracker recording (7.5 Hz, 0.133 s between scans) fusing the previous scan put
  /// walkers behind: MOTP 0.175 m against 0.122 m with the scan alone [s].
  double aggregate_window_s{0.1};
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
  std::uint32_t batches{0};             ///< batches offered this cycle
  std::uint32_t points{0};              ///< points fused this cycle (all its updates)
  std::uint32_t updates{0};             ///< tracker updates this cycle
  std::uint64_t total_updates{0};       ///< since start
  std::uint64_t truncated_points{0};    ///< since start: points beyond a sensor's capacity
  std::uint64_t unknown_sensor{0};      ///< since start: batches of a sensor not configured
  std::uint64_t late_batches{0};        ///< since start: stamp at/before the last update
  std::uint64_t superseded_batches{0};  ///< since start: replaced before their update
  std::uint32_t clusters{0};            ///< of the last update
  std::uint32_t tracks{0};              ///< output this cycle
};

class FusionCycle {
 public:
  /// Batches of one sensor held beyond aggregate_scans, for the ones that arrive between two
  /// finish() calls (each gets its own update).
  static constexpr std::size_t kPendingSlots = 4;

  /// `max_points_per_sensor[i]`: the most points a batch of sensor i carries.
  /// @note Allocates everything it will ever need here.
  FusionCycle(const FusionParams& params, std::span<const std::size_t> max_points_per_sensor);

  /// Starts a cycle.
  void begin();
  /// Offers one sensor batch (points in the base frame at the batch's stamp); it is held for the
  /// next finish(). Points beyond the sensor's capacity, and batches of unknown sensors, are
  /// counted and dropped.
  void add_batch(const BatchHeader& header, std::span<const ObstaclePoint> points);
  /// Runs one tracker update per new batch stamp, in time order, and predicts the output to
  /// output_stamp_ns() (see the header comment). `odometry`: the robot's poses in the odometry
  /// frame; empty: the robot stands.
  void finish(MonoTimeNs stamp_ns, const PoseHistory& odometry);
  /// The same for a caller that only knows `T_prev_curr`, the base motion since the last
  /// finish(): it is taken as uniform between the two finish() stamps.
  void finish(MonoTimeNs stamp_ns, const Pose2D& T_prev_curr);

  /// The stamp the output refers to: max(stamp_ns of finish(), the last update's stamp).
  MonoTimeNs output_stamp_ns() const { return output_stamp_ns_; }
  /// The stamp of the last tracker update (the newest batch used), 0 before the first.
  MonoTimeNs update_stamp_ns() const { return last_update_ns_; }
  /// Sensors whose batches were fused in this cycle's updates (bit i = sensor i).
  std::uint32_t fused_sensor_mask() const { return fused_mask_; }

  /// The tracks at output_stamp_ns() (see above).
  std::span<const Track> tracks() const { return output_tracks_; }
  /// The footprint cells of an output track, in the frame of output_stamp_ns().
  std::span<const GridCell> footprint(const Track& t) const {
    return std::span<const GridCell>(output_cells_).subspan(t.footprint_first, t.footprint_count);
  }
  /// The occupied cells at output_stamp_ns(), for the decision's raw-occupancy backstop.
  OccupiedCellDiscs occupied_discs() const {
    return {output_centres_, grid_.occupied_discs().radius_m};
  }
  const FusionGrid& grid() const { return grid_; }
  const Clustering& clustering() const { return clustering_; }
  const Tracker& tracker() const { return tracker_; }
  const FusionCycleStats& stats() const { return stats_; }

 private:
  struct HeldBatch {
    std::vector<ObstaclePoint> points;  ///< capacity fixed at construction
    MonoTimeNs stamp_ns{0};
    bool valid{false};
    bool pending{false};  ///< added, not yet used for an update (or found late)
  };

  std::size_t slots_per_sensor() const { return slots_; }
  /// Fuses every batch the update at `stamp_ns` sees (header comment) into the grid.
  void build_grid(MonoTimeNs stamp_ns, const PoseHistory& odometry);
  void update_at(MonoTimeNs stamp_ns, const PoseHistory& odometry);
  void predict_output(const PoseHistory& odometry);

  FusionParams params_;
  std::size_t slots_{1};
  std::vector<HeldBatch> held_;  ///< slots_ per sensor: sensor i at [i * slots_, (i + 1) * slots_)
  std::vector<std::uint32_t> next_slot_;  ///< per sensor: the held batch the next one replaces
  std::vector<std::uint32_t> order_;      ///< pending held batches, sorted by stamp
  std::vector<ObstaclePoint> scratch_;
  std::uint32_t fused_mask_{0};
  FusionGrid grid_;
  Clustering clustering_;
  Tracker tracker_;
  BranchAndBoundAligner aligner_;
  FusionCycleStats stats_;
  bool have_update_{false};
  MonoTimeNs last_update_ns_{0};
  Pose2D last_update_pose_;  ///< odometry pose at last_update_ns_
  bool last_update_pose_known_{false};
  MonoTimeNs output_stamp_ns_{0};
  std::vector<Track> output_tracks_;
  std::vector<GridCell> output_cells_;
  std::vector<Eigen::Vector2d> output_centres_;
  // finish(stamp, T_prev_curr): the motions composed into poses.
  PoseHistory own_odometry_;
  Pose2D own_pose_;
};

}  // namespace safetrack
