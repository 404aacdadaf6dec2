#pragma once
// The tracker of the full method: composite/split hypotheses, association by feature distance,
// a constant-velocity Kalman filter with ego-motion compensation, and track management. It has
// the API of ClusterTracker and replaces it in FusionCycle.
//
// One update():
//   1. stamp check: a stamp that does not advance is skipped and counted (never dt <= 0); the
//      robot motion of a skipped cycle is kept and applied with the next one; after
//      max_skipped_stamps skips in a row the stamp becomes the new time base (clock reset)
//   2. odometry check: a motion beyond max_ego_speed_mps * dt + ego_margin_m (or the yaw
//      equivalent), or not finite, is not applied; every track's velocity is reset and its
//      position covariance grown by the largest plausible motion (odometry_resets)
//   3. predict every track (CV model) and move it into the current frame (state, covariance and
//      shape: its last cells moved by its predicted displacement and the robot's motion); a
//      coasting track that is not moving is held in place instead, unless its velocity is a
//      converged walk (below)
//   4. hypotheses: clusters + composites + splits (hypotheses.hpp)
//   5. association: feature distance, k-d tree candidates, greedy exclusive (association.hpp)
//   6. measurement: the hypothesis centroid, or the shape aligner's position if one is set;
//      Joseph-form update; a non-finite result re-initialises the track (filter_resets)
//   7. management (below); unexplained clusters (and unexplained split parts) start tracks
//   8. classification: moving / stationary with hysteresis, velocity converged flag
//   9. scene flags: static_background, structure_id, dynamic_candidate (scene_model.hpp)
//
// Fragments and duplicates (small objects, at most fragment_max_cells cells; each step can be
// switched off by its parameter). A walking person is two feet that part and meet; a foot that
// swings out of last cycle's shape is not explained by any hypothesis. So, after association:
//   - an unexplained fragment whose cells come within fragment_gap_m of the cells measured for a
//     small track joins that track's shape and features (not its measurement): next cycle its
//     cells are part of the predicted shape and the composite forms;
//   - unexplained fragments within birth_group_radius_m of each other start one track;
//   - two small tracks within duplicate_radius_m with velocities within
//     duplicate_max_speed_difference_mps, for duplicate_merge_cycles cycles in a row, moving or
//     not: the younger joins the older (deleted, counted). The legs of a person who stands
//     still are one object as much as those of a walker (on a real recording, a standing
//     person born as two leg tracks kept two ids for as long as they stood). Two people walking
//     shoulder to shoulder, or two chair legs, may become one track: their cells stay in the
//     footprint, so the safety decision sees all of them.
//
// Track management:
//   tentative --confirm_hits consecutive hits--> confirmed --miss--> coasting --hit--> confirmed
//   tentative --tentative_max_misses consecutive misses--> deleted
//   coasting  --not measured for coast_max_s, or position sigma > max_position_sigma_m, or
//               predicted outside the grid--> deleted
//   Ids are 64-bit, increasing from 1, never reused.
// Coasting uses the model the Predictor uses for the track (prediction.hpp): a moving track
// coasts on its velocity (CV, covariance growing); a track that is not moving is held in place
// (cv_predict_standing: world-fixed position, the robot's motion applied, P + Q), so its velocity
// uncertainty, the filter's steady state or a new track's unconverged prior, does not flow into
// its position while nobody measures it. Integrated by the CV model it grew the position sigma
// by about 0.05 m per cycle, which enlarged the predicted shape of unseen furniture toward the
// robot and widened the association gate until the track took a neighbouring object's
// measurement with a spurious velocity. A standing obstacle that starts to walk is covered by the
// decision's human speed floor, as for a measured one; once measured again it is a tracked
// obstacle at once. The first missed cycle is still predicted with CV (the prediction precedes
// the association that finds it missed). Exception: a track that is not moving but whose
// velocity is converged (velocity_converged, as of the previous cycle) and faster than
// moving_enter_mps coasts on it (CV): a walking person whose moving evidence is not complete
// yet (just born, or just out of a composite with the person beside them) and who is hidden for
// a moment. Held in place, such a track stayed behind the walking person and re-association
// failed (walk_together). Coasting grows the velocity uncertainty by the process noise, so the
// exception lasts a few cycles (a walk converged at 0.3 m/s sigma: about 6) before the track is
// held; an unconverged velocity (a new track's prior) or a slow one is held from the first
// missed cycle on, as for furniture.
// Moving: velocity converged (largest velocity sigma <= velocity_converged_sigma_mps) and
// speed > moving_enter_mps and speed > moving_sigma_factor * sigma(speed), and (evidence) the
// track's position has moved by at least moving_min_displacement_m from where it was
// moving_window_s ago, or from where it was born if it is younger, and it is measured this cycle
// (a coasting track's predicted motion is no evidence); back to stationary when
// speed < moving_leave_mps. The evidence is a small fixed ring of past positions per track,
// moved into the current frame with the robot's motion every cycle like the state (a world-fixed
// point stays where it was); an odometry reset clears it. A wall fragment that is born, drifts a
// few centimetres per cycle as its visible cells change, and dies has a velocity estimate but no
// displacement, so it stays stationary. A track whose velocity was reset keeps its
// classification until its velocity has converged again.
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "safetrack/core/association.hpp"
#include "safetrack/core/clustering.hpp"
#include "safetrack/core/fusion_grid.hpp"
#include "safetrack/core/hypotheses.hpp"
#include "safetrack/core/kalman_cv.hpp"
#include "safetrack/core/param_archive.hpp"
#include "safetrack/core/pose2d.hpp"
#include "safetrack/core/scene_model.hpp"
#include "safetrack/core/track.hpp"

namespace safetrack {

struct TrackerParams {
  int max_tracks{1024};              ///< tracks beyond this are not started; counted as overflow
  int confirm_hits{2};               ///< consecutive hits to confirm a tentative track
  int tentative_max_misses{2};       ///< consecutive misses that delete a tentative track
  double confirm_min_age_s{0.1};     ///< ... and seen for at least this long [s]
  double coast_max_s{1.0};           ///< a track not measured for this long is deleted [s]
  double max_position_sigma_m{1.5};  ///< a coasting track more uncertain than this is deleted [m]
  double moving_enter_mps{0.30};     ///< speed above which a track becomes moving [m/s]
  double moving_leave_mps{0.15};     ///< speed below which a moving track becomes stationary [m/s]
  double moving_sigma_factor{2.0};   ///< speed must exceed this many of its std deviations [1]
  double moving_min_displacement_m{0.4};  ///< and the position must have moved this far [m]
  double moving_window_s{1.0};            ///< ... from where it was this long ago (or at birth) [s]
  double straight_edge_sigma_m{0.3};      ///< longer straight shapes: only motion across counts [m]
  double velocity_converged_sigma_mps{0.5};  ///< velocity sigma (largest axis) of "converged"
  int max_skipped_stamps{10};                ///< then a stamp behind the last is the new time base
  double max_ego_speed_mps{3.0};             ///< fastest plausible robot translation [m/s]
  double max_ego_yaw_rate_radps{3.0};        ///< fastest plausible robot rotation [rad/s]
  double ego_margin_m{0.05};    ///< odometry translation always plausible per cycle [m]
  double ego_margin_rad{0.05};  ///< odometry rotation always plausible per cycle [rad]
  int fragment_max_cells{16};   ///< clusters up to this size may be fragments [cells]
  double fragment_gap_m{0.4};   ///< unexplained fragment this near a small object joins it [m]
  double birth_group_radius_m{0.45};  ///< unexplained fragments closer: one new track [m]
  int duplicate_merge_cycles{10};     ///< cycles side by side that make two tracks one (0: off)
  double duplicate_radius_m{0.45};    ///< position distance of two duplicate tracks [m]
  double duplicate_max_speed_difference_mps{1.5};  ///< of two duplicates' velocities [m/s]
  KalmanCvParams filter;
  HypothesisParams hypotheses;
  AssociationParams association;
  SceneParams scene;

  template <typename Archive>
  void serialize(Archive& a) {
    a("max_tracks", max_tracks, Bounds{1, 65535}, "most tracks kept; more are counted as overflow");
    a("confirm_hits", confirm_hits, Bounds{1, 100},
      "consecutive updates with a measurement (one per scan) that confirm a track: 2 scans, "
      "so one spurious return is never confirmed and a person seen by a 7.5 Hz lidar is "
      "confirmed 0.13 s after it is first seen");
    a("confirm_min_age_s", confirm_min_age_s, Bounds{0.0, 10.0},
      "a track is confirmed only once it has also been seen this long: updates come per batch, "
      "so with two 15 Hz lidars confirm_hits alone would confirm a 33 ms flicker; 0.1 s is one "
      "scan period of a 10 Hz lidar (a 7.5 Hz lidar's second scan confirms) [s]");
    a("tentative_max_misses", tentative_max_misses, Bounds{1, 100},
      "consecutive updates without a measurement after which a tentative track is deleted: 2, "
      "because a walker's legs cross about twice a second and one hides the other for about a "
      "scan");
    a("coast_max_s", coast_max_s, Bounds{0.0, 60.0, Bounds::kOpenMin},
      "a confirmed track not measured for this long is deleted [s]");
    a("max_position_sigma_m", max_position_sigma_m, Bounds{0.0, 100.0, Bounds::kOpenMin},
      "a coasting track whose position standard deviation exceeds this is deleted [m]");
    a("moving_enter_mps", moving_enter_mps, Bounds{0.0, 10.0},
      "speed above which a track is classified as moving [m/s]");
    a("moving_leave_mps", moving_leave_mps, Bounds{0.0, 10.0},
      "speed below which a moving track is classified as stationary [m/s]");
    a("moving_sigma_factor", moving_sigma_factor, Bounds{0.0, 100.0},
      "to become moving, the speed must also exceed this many standard deviations of the speed "
      "estimate [1]");
    a("moving_min_displacement_m", moving_min_displacement_m, Bounds{0.0, 10.0},
      "to become moving, the track's position must also have moved this far from where it was "
      "moving_window_s ago (or from where it was born, if younger; positions moved into the "
      "current frame by odometry): keeps drifting fragments of static objects stationary; "
      "0 = off [m]");
    a("moving_window_s", moving_window_s, Bounds{0.0, 60.0, Bounds::kOpenMin},
      "the displacement of moving_min_displacement_m is measured over at most this time [s]");
    a("straight_edge_sigma_m", straight_edge_sigma_m, Bounds{0.0, 10.0},
      "a footprint whose spread along its main axis exceeds this standard deviation (0.3 m: a "
      "straight segment of about 1 m, longer than a person's pair of legs) and is 4 times its "
      "spread across is a straight edge: only the velocity and displacement across it count as "
      "evidence of moving (a wall's visible part slides along it as the robot passes); the "
      "filter's velocity is not changed; 0 = off [m]");
    a("velocity_converged_sigma_mps", velocity_converged_sigma_mps,
      Bounds{0.0, 10.0, Bounds::kOpenMin},
      "velocity standard deviation (largest axis) below which the velocity counts as converged "
      "[m/s]");
    a("max_skipped_stamps", max_skipped_stamps, Bounds{1, 100000},
      "updates whose stamp does not advance are skipped; after this many in a row the stamp is "
      "taken as the new time base (a clock reset), so tracking never stalls");
    a("max_ego_speed_mps", max_ego_speed_mps, Bounds{0.0, 50.0, Bounds::kOpenMin},
      "fastest plausible robot translation; odometry beyond resets track velocities [m/s]");
    a("max_ego_yaw_rate_radps", max_ego_yaw_rate_radps, Bounds{0.0, 50.0, Bounds::kOpenMin},
      "fastest plausible robot rotation; odometry beyond resets track velocities [rad/s]");
    a("ego_margin_m", ego_margin_m, Bounds{0.0, 10.0},
      "odometry translation per cycle that is always plausible, on top of the speed bound [m]");
    a("ego_margin_rad", ego_margin_rad, Bounds{0.0, 3.2},
      "odometry rotation per cycle that is always plausible, on top of the rate bound [rad]");
    a("fragment_max_cells", fragment_max_cells, Bounds{1, 10000},
      "clusters with at most this many cells may be fragments of an object (a person's foot); "
      "larger ones always start a track of their own [cells]");
    a("fragment_gap_m", fragment_gap_m, Bounds{0.0, 5.0},
      "an unexplained fragment whose cells come this close to the cells of a small measured "
      "object joins that track's shape (not its measurement) instead of starting a track; "
      "0 = off [m]");
    a("birth_group_radius_m", birth_group_radius_m, Bounds{0.0, 5.0},
      "unexplained fragments whose centroids are closer than this start one track (the two feet "
      "of a person); 0 = off [m]");
    a("duplicate_merge_cycles", duplicate_merge_cycles, Bounds{0, 1000},
      "two small tracks measured within duplicate_radius_m of each other with velocities within "
      "duplicate_max_speed_difference_mps, moving or standing, for this many consecutive "
      "cycles are one object: the younger joins the older (the two feet "
      "of a person); 0 = off");
    a("duplicate_radius_m", duplicate_radius_m, Bounds{0.0, 5.0},
      "largest distance between the positions of two tracks that may be duplicates [m]");
    a("duplicate_max_speed_difference_mps", duplicate_max_speed_difference_mps, Bounds{0.0, 20.0},
      "largest velocity difference of two tracks that may be duplicates [m/s]");
    a.nested("filter", filter);
    a.nested("hypotheses", hypotheses);
    a.nested("association", association);
    a.nested("scene", scene);
  }
};

struct TrackerCounters {
  std::uint64_t created{0};
  std::uint64_t deleted{0};
  std::uint64_t overflow{0};             ///< new tracks not started for max_tracks
  std::uint64_t skipped_stamps{0};       ///< updates whose stamp did not advance
  std::uint64_t stamp_resyncs{0};        ///< times a stamp behind the last became the time base
  std::uint64_t odometry_resets{0};      ///< updates whose robot motion was implausible
  std::uint64_t filter_resets{0};        ///< tracks re-initialised after a non-finite filter result
  std::uint64_t hypothesis_overflow{0};  ///< composite/split hypotheses dropped
  std::uint64_t cluster_overflow{0};     ///< clusters beyond max_clusters, not tracked
  std::uint64_t overlap_overflow{0};     ///< grown-shape overlap pairs dropped (composites)
  std::uint64_t candidate_overflow{0};   ///< association pairs dropped
  std::uint64_t shape_overflow{0};       ///< coasting tracks whose shape did not fit the buffer
  std::uint64_t composites{0};           ///< composite hypotheses added
  std::uint64_t split_parts{0};          ///< split hypotheses added
  std::uint64_t composites_taken{0};     ///< tracks updated with a composite hypothesis
  std::uint64_t splits_taken{0};         ///< tracks updated with a split hypothesis
  std::uint64_t aligned{0};              ///< measurements refined by the shape aligner
  std::uint64_t fragments_absorbed{0};   ///< unexplained fragments joined to a measured track
  std::uint64_t duplicates_merged{0};    ///< tracks that joined an older duplicate (deleted)
};

/// What the shape aligner sees of one associated (track, hypothesis) pair. All cells are of the
/// current grid (duplicates removed); spans are valid during the call only.
struct ShapeAlignmentQuery {
  std::uint64_t track_id{0};
  std::span<const GridCell> previous_cells;   ///< the track's shape last cycle, ego-compensated
  std::span<const GridCell> predicted_cells;  ///< previous_cells moved by the predicted motion
  std::span<const GridCell> measured_cells;   ///< the associated hypothesis this cycle
  Eigen::Vector2d previous_position{Eigen::Vector2d::Zero()};   ///< track last cycle [m]
  Eigen::Vector2d predicted_position{Eigen::Vector2d::Zero()};  ///< CV prediction [m]
  Eigen::Vector2d centroid{Eigen::Vector2d::Zero()};            ///< the hypothesis centroid [m]
  Eigen::Matrix2d innovation_covariance{Eigen::Matrix2d::Identity()};  ///< of the centroid [m^2]
  GridGeometry geometry;
  double dt_s{0.0};
  /// Tracker updates so far (this one included): tells an aligner which calls share a cycle.
  std::uint64_t cycle{0};
  /// The current base frame in the tracker's odometry frame: the composition of every robot
  /// motion the tracker applied (an implausible motion is applied as none). An aligner that keeps
  /// shapes over several cycles moves them into the current frame with it.
  Pose2D T_odom_curr;
  /// TrackerCounters::odometry_resets: when it changes, the robot moved by an unknown amount and
  /// shapes kept from earlier cycles no longer lie where T_odom_curr puts them.
  std::uint64_t odometry_resets{0};
};

struct ShapeAlignmentResult {
  bool valid{false};  ///< false: the tracker uses the hypothesis centroid
  /// The measured position to update the track with, e.g. predicted_position + the cell
  /// displacement that lays predicted_cells onto measured_cells [m].
  Eigen::Vector2d position{Eigen::Vector2d::Zero()};
  double variance_m2{0.0};  ///< per-axis noise of that position; <= 0: the centroid's R [m^2]
};

/// Plug-in for shape alignment (branch and bound over translations of the track's cells):
///
///   class BranchAndBound final : public ShapeAligner {
///     ShapeAlignmentResult align(const ShapeAlignmentQuery& q) override {
///       const AlignmentResult r = align_shapes(q.predicted_cells, q.measured_cells, p_, ws_);
///       if (!r.aligned()) return {};
///       const double res = q.geometry.resolution_m;
///       return {true, q.predicted_position + res * Eigen::Vector2d(r.dx_cells, r.dy_cells)};
///     }
///   };
///   tracker.set_shape_aligner(&branch_and_bound);
class ShapeAligner {
 public:
  virtual ~ShapeAligner() = default;
  /// Called on the fusion thread once per associated pair per update(); must not allocate.
  virtual ShapeAlignmentResult align(const ShapeAlignmentQuery& query) = 0;
};

class Tracker {
 public:
  /// `max_clusters` as the clustering's, `max_cells` the grid's cell count, `grid` the grid the
  /// clusters come from (cell geometry).
  /// @note Allocates everything here; update() never allocates.
  Tracker(const TrackerParams& params, int max_clusters, int max_cells, const GridParams& grid);

  /// One cycle. `T_prev_curr` is the pose of the current base frame in the previous one (the
  /// robot's motion since the last cycle, from odometry); tracks are moved into the current frame.
  /// With `grid` (the grid `clustering` ran on), split parts get exact per-cell features.
  void update(const Clustering& clustering, MonoTimeNs stamp_ns, const Pose2D& T_prev_curr,
              const FusionGrid* grid = nullptr);

  std::span<const Track> tracks() const { return tracks_; }
  /// Cells of a track's shape this cycle: the measured hypothesis's cells, or for a coasting
  /// track its predicted cells.
  std::span<const GridCell> footprint(const Track& t) const {
    return std::span<const GridCell>(shape_cells_).subspan(t.footprint_first, t.footprint_count);
  }
  const TrackerCounters& counters() const { return counters_; }
  const TrackerParams& params() const { return params_; }

  /// Sets the plug-in that refines measured positions (non-owning; nullptr: centroids).
  void set_shape_aligner(ShapeAligner* aligner) { aligner_ = aligner; }
  /// Bit k: sensor k measures heights (a depth camera); their d_k includes heights.
  void set_height_sensor_mask(std::uint32_t mask) { height_sensor_mask_ = mask; }

  /// Filter state of track i (same order as tracks()).
  const CvState& filter_state(std::size_t i) const { return internal_[i].kf; }
  /// Whether an unmeasured track is predicted on its velocity (constant velocity) rather than
  /// held in place: it moves, or its velocity is a converged walk (above moving_enter_mps).
  bool predicts_on_velocity(const Track& t, const CvState& kf) const {
    return t.is_moving ||
           (t.velocity_converged && kf.x.tail<2>().norm() > params_.moving_enter_mps);
  }
  /// This cycle's hypotheses and association, for tests and diagnostics.
  const HypothesisGenerator& hypotheses() const { return generator_; }
  const Associator& associator() const { return associator_; }
  const SceneModel& scene() const { return scene_; }

 private:
  /// Past positions for the moving evidence (current frame): a ring of kHistory samples, at
  /// least moving_window_s / (kHistory - 2) apart, so the one moving_window_s ago is kept.
  static constexpr std::size_t kHistory = 8;
  /// Main-axis to cross-axis standard deviation ratio of a straight edge (straight_edge_sigma_m).
  static constexpr double kStraightEdgeRatio = 4.0;
  struct Internal {
    CvState kf;
    std::array<Eigen::Vector2d, kHistory> history{};  ///< current frame [m]
    std::array<MonoTimeNs, kHistory> history_ns{};
    std::uint32_t history_count{0};  ///< valid samples; the newest is at history_next - 1
    std::uint32_t history_next{0};
    ObjectFeatures features;
    std::uint32_t shape_first{0};  ///< into shape_cells_ (last cycle's until the swap)
    std::uint32_t shape_count{0};
    std::uint32_t predicted_first{0};  ///< into predicted_cells_
    std::uint32_t predicted_count{0};
    Eigen::Vector2d previous_position{Eigen::Vector2d::Zero()};  ///< current frame
    bool reclassify_after_reset{false};
    bool merged_away{false};             ///< joined an older duplicate this cycle
    std::uint64_t duplicate_partner{0};  ///< id of the track it was measured beside
    std::uint32_t duplicate_cycles{0};   ///< consecutive cycles beside that track
  };

  void predict_tracks(double dt_s, const Pose2D& motion, bool odometry_reset, double ego_bound_m);
  void write_cells(std::span<const GridCell> cells, Internal& in);
  void absorb_fragments(const Clustering& clustering);
  double extent_of(std::span<const GridCell> cells, const Eigen::Vector2d& centre) const;
  void start_tracks(const Clustering& clustering, MonoTimeNs stamp_ns);
  void start_track(std::span<const GridCell> cells, const ObjectFeatures& features,
                   MonoTimeNs stamp_ns, std::uint8_t measured_by);
  void classify(Track& t, Internal& in, MonoTimeNs stamp_ns) const;
  /// Records the position for the moving evidence; returns the displacement vector from the anchor
  /// (where the track was moving_window_s ago, or its oldest sample) [m].
  Eigen::Vector2d record_and_displacement(Internal& in, MonoTimeNs stamp_ns) const;
  void centroid_and_spread(std::span<const GridCell> cells, Eigen::Vector2d& mean,
                           Eigen::Matrix2d& spread) const;

  TrackerParams params_;
  GridGeometry geometry_;
  HypothesisGenerator generator_;
  Associator associator_;
  PointIndex2D birth_index_;
  SceneModel scene_;
  ShapeAligner* aligner_{nullptr};
  std::uint32_t height_sensor_mask_{0};

  std::vector<Track> tracks_;
  std::vector<Internal> internal_;
  std::vector<GridCell> shape_cells_;       ///< this cycle's shapes (footprints)
  std::vector<GridCell> next_shape_cells_;  ///< being written during update()
  std::vector<GridCell> predicted_cells_;
  std::vector<GridCell> previous_cells_;  ///< scratch for the aligner
  std::vector<std::uint32_t> cell_mark_;  ///< per grid cell: dedup stamp
  std::uint32_t mark_{0};
  std::vector<TrackShape> shapes_;
  std::vector<TrackPrediction> predictions_;
  std::vector<Eigen::Matrix2d> measurement_cov_;
  std::vector<std::uint8_t> measured_;           ///< per track this cycle
  std::vector<std::uint32_t> birth_candidates_;  ///< cluster indices
  std::vector<Eigen::Vector2d> birth_positions_;
  std::vector<std::uint32_t> birth_parent_;    ///< union-find over birth_candidates_
  std::vector<std::uint64_t> birth_order_;     ///< (group root << 32) | candidate
  std::vector<std::int32_t> fragment_owner_;   ///< per cluster: track it joined, or -1
  std::vector<std::uint64_t> fragment_pairs_;  ///< (track << 32) | cluster, sorted
  std::vector<std::uint32_t> small_tracks_;    ///< measured tracks with small hypotheses
  std::vector<Eigen::Vector2d> small_positions_;
  bool have_stamp_{false};
  MonoTimeNs last_stamp_ns_{0};
  std::uint32_t consecutive_skips_{0};
  Pose2D pending_motion_;
  Pose2D T_odom_curr_;  ///< every applied motion composed (ShapeAlignmentQuery::T_odom_curr)
  std::uint64_t cycles_{0};
  std::uint64_t next_id_{1};
  TrackerCounters counters_;
};

}  // namespace safetrack
