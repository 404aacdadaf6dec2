#pragma once
// Constant-velocity prediction of tracks over a fixed horizon, with the shape of each object
// enlarged by its growing position uncertainty. Feeds the safety decision (safety_decision.hpp).
//
// For a track with state (x, y, vx, vy) and covariance P0 (its filter's), at t_k = k * step_s,
// k = 0..N, N = round(horizon_s / step_s):
//   moving       p_k = p_0 + v t_k
//                P_k = F P_{k-1} F^T + Q,   F = [I dt I; 0 I],  dt = step_s
//                Q = sigma_a^2 [dt^4/4 I, dt^3/2 I; dt^3/2 I, dt^2 I]
//                (discrete white-noise acceleration, piecewise constant over a step: the growth
//                 of the uncertainty depends on step_s, so tune sigma_a with the step in use)
//   stationary   p_k = p_0, P_k = P_0 (is_moving false: the tracker says it stands; the human
//                speed floor of the decision covers a person who starts to walk; a coasting
//                stationary track is held in place by the tracker too, so P_0 does not grow
//                with its velocity uncertainty while it is not measured, unless its velocity
//                is a converged walk, tracker.hpp)
// Enlarged shape at t_k: every footprint cell centre moved by p_k - p_0, each cell a disc of
// radius_m = enlargement_sigmas * sqrt(largest eigenvalue of the position block of P_k) + half
// the cell diagonal (a disc that covers the square cell). The cells are kept as offsets from the
// track position, not materialised per step. A footprint that does not fit the cell buffer is
// replaced by one disc around the track position whose radius also covers the footprint's extent
// (conservative, counted as shape_overflow).
//
// A track with a non-finite state or covariance is kept without steps (PredictedTrack::finite
// false): the decision takes it as contact, so a NaN never removes an obstacle.
//
// Pure: no clocks, threads, I/O; allocates only in the constructor.
#include <Eigen/Core>
#include <cstdint>
#include <span>
#include <vector>

#include "safetrack/core/clustering.hpp"
#include "safetrack/core/hypotheses.hpp"
#include "safetrack/core/param_archive.hpp"
#include "safetrack/core/track.hpp"

namespace safetrack {

class Tracker;
class FusionCycle;

struct PredictionParams {
  double horizon_s{2.0};           ///< how far ahead tracks are predicted [s]
  double step_s{0.1};              ///< time between two predicted positions [s]
  double accel_sigma_mps2{1.0};    ///< std deviation of an object's unknown acceleration [m/s^2]
  double enlargement_sigmas{2.0};  ///< shapes grow by this many position std deviations [1]
  int max_tracks{1024};            ///< tracks predicted per cycle; more are counted [1]
  int max_shape_cells{16384};      ///< footprint cells kept per cycle, all tracks together [1]

  template <typename Archive>
  void serialize(Archive& a) {
    a("horizon_s", horizon_s, Bounds{0.0, 10.0, Bounds::kOpenMin},
      "how far ahead tracks are predicted [s]");
    a("step_s", step_s, Bounds{0.001, 1.0}, "time between two predicted positions [s]");
    a("accel_sigma_mps2", accel_sigma_mps2, Bounds{0.0, 20.0},
      "standard deviation of an object's unknown acceleration, piecewise constant over a step; "
      "sets how fast the predicted position uncertainty grows [m/s^2]");
    a("enlargement_sigmas", enlargement_sigmas, Bounds{0.0, 10.0},
      "a predicted shape is enlarged by this many standard deviations of its position [1]");
    a("max_tracks", max_tracks, Bounds{1, 65535},
      "most tracks predicted per cycle; more are not predicted and are counted [1]");
    a("max_shape_cells", max_shape_cells, Bounds{1, 1000000},
      "footprint cells kept per cycle over all tracks; a footprint that does not fit becomes a "
      "disc covering it [1]");
  }
};

/// One predicted position of a track.
struct PredictedStep {
  double t_s{0.0};                                      ///< time after the cycle stamp [s]
  Eigen::Vector2d position{Eigen::Vector2d::Zero()};    ///< track position [m]
  Eigen::Matrix2d covariance{Eigen::Matrix2d::Zero()};  ///< of the position [m^2]
  double sigma_m{0.0};   ///< sqrt of the largest eigenvalue of `covariance` [m]
  double radius_m{0.0};  ///< each shape cell is a disc of this radius at this step [m]
};

/// A track's prediction: the enlarged shape at step k is { steps[k].position + o | o in
/// shape_offsets }, each a disc of steps[k].radius_m. Spans stay valid until the next predict.
struct PredictedTrack {
  std::uint64_t track_id{0};
  /// false: its state or covariance is not finite; no steps, no shape: the decision takes it
  /// as contact (kCauseNonFinite) instead of losing it.
  bool finite{true};
  bool moving{false};  ///< predicted with its velocity (false: held in place)
  Eigen::Vector2d velocity{Eigen::Vector2d::Zero()};  ///< used for the prediction [m/s]
  /// The filter's velocity, also for a track held in place, and the square root of the largest
  /// eigenvalue of its covariance: the decision's upper confidence bound of the speed.
  Eigen::Vector2d tracked_velocity{Eigen::Vector2d::Zero()};  ///< [m/s]
  double velocity_sigma_mps{0.0};                             ///< [m/s]
  std::uint32_t sensor_mask{0};  ///< Track::sensor_mask: the sensors that saw it
  float min_z_m{0.0F};           ///< its points' height range (Track) [m]
  float max_z_m{0.0F};
  std::span<const PredictedStep> steps;
  std::span<const Eigen::Vector2d> shape_offsets;  ///< cell centres minus track position [m]
  double shape_extent_m{0.0};                      ///< largest |offset| [m]
};

struct PredictionCounters {
  std::uint64_t track_overflow{0};  ///< tracks not predicted for max_tracks
  std::uint64_t shape_overflow{0};  ///< footprints replaced by a covering disc
  std::uint64_t not_finite{0};      ///< tracks with a non-finite state or covariance (finite false)
};

class Predictor {
 public:
  /// `grid` gives the cell geometry of the footprints.
  /// @note Allocates everything here; the other members never allocate.
  Predictor(const PredictionParams& params, const GridGeometry& grid);

  /// Forgets last cycle's predictions.
  void clear();
  /// Predicts one track with its footprint cells (Tracker::footprint(t)). With `assume_stationary`
  /// the track is held in place whatever its classification.
  /// A track whose state or covariance is not finite is kept without steps (finite false,
  /// counted), so that the decision sees it.
  /// @return false (counted) when max_tracks are already predicted or the state is not finite.
  bool add(const Track& track, std::span<const GridCell> footprint, bool assume_stationary = false);
  /// clear() and add() for every track of the tracker.
  void predict(const Tracker& tracker, bool assume_stationary = false);
  /// clear() and add() for every output track of the cycle (at its output_stamp_ns(): the
  /// tracker's states predicted to the cycle's stamp, fusion_cycle.hpp). What the daemon uses.
  void predict(const FusionCycle& cycle, bool assume_stationary = false);

  std::span<const PredictedTrack> tracks() const { return tracks_; }
  /// Number of predicted positions per track, N + 1 (t = 0 included).
  int step_count() const { return step_count_; }
  const PredictionParams& params() const { return params_; }
  const PredictionCounters& counters() const { return counters_; }

 private:
  PredictionParams params_;
  GridGeometry geometry_;
  int step_count_{0};
  double cell_radius_m_{0.0};
  std::vector<PredictedTrack> tracks_;
  std::vector<PredictedStep> steps_;      ///< max_tracks * step_count, never resized
  std::vector<Eigen::Vector2d> offsets_;  ///< max_shape_cells + max_tracks, never resized
  std::size_t offsets_used_{0};
  PredictionCounters counters_;
};

}  // namespace safetrack
