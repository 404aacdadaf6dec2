#include "safetrack/core/prediction.hpp"

#include <algorithm>
#include <cmath>

#include "safetrack/core/fusion_cycle.hpp"
#include "safetrack/core/kalman_cv.hpp"
#include "safetrack/core/tracker.hpp"

namespace safetrack {

namespace {

// Discrete white-noise acceleration over one step (Bar-Shalom): Q = sigma_a^2 G G^T,
// G = [dt^2/2 I; dt I].
CvMatrix piecewise_acceleration_noise(double dt_s, double accel_sigma_mps2) {
  const double var = accel_sigma_mps2 * accel_sigma_mps2;
  const double dt2 = dt_s * dt_s;
  CvMatrix Q = CvMatrix::Zero();
  Q(0, 0) = Q(1, 1) = var * dt2 * dt2 / 4.0;
  Q(0, 2) = Q(2, 0) = Q(1, 3) = Q(3, 1) = var * dt2 * dt_s / 2.0;
  Q(2, 2) = Q(3, 3) = var * dt2;
  return Q;
}

// Square root of the largest eigenvalue: the largest standard deviation of a 2D block.
double position_sigma(const Eigen::Matrix2d& covariance) {
  return std::sqrt(std::max(0.0, largest_eigenvalue(covariance)));
}

}  // namespace

Predictor::Predictor(const PredictionParams& params, const GridGeometry& grid)
    : params_(params), geometry_(grid) {
  step_count_ = static_cast<int>(std::lround(params_.horizon_s / params_.step_s)) + 1;
  cell_radius_m_ = 0.5 * std::sqrt(2.0) * geometry_.resolution_m;
  const auto max_tracks = static_cast<std::size_t>(params_.max_tracks);
  tracks_.reserve(max_tracks);
  steps_.resize(max_tracks * static_cast<std::size_t>(step_count_));
  // One spare offset per track: the covering disc of a footprint that does not fit.
  offsets_.resize(static_cast<std::size_t>(params_.max_shape_cells) + max_tracks);
}

void Predictor::clear() {
  tracks_.clear();
  offsets_used_ = 0;
}

bool Predictor::add(const Track& track, std::span<const GridCell> footprint,
                    bool assume_stationary) {
  if (tracks_.size() >= static_cast<std::size_t>(params_.max_tracks)) {
    ++counters_.track_overflow;
    return false;
  }
  CvVector x;
  x << track.x_m, track.y_m, track.vx_mps, track.vy_mps;
  CvMatrix P =
      Eigen::Map<const Eigen::Matrix<double, 4, 4, Eigen::RowMajor>>(track.covariance.data());
  P = 0.5 * (P + P.transpose());
  PredictedTrack out;
  out.track_id = track.id;
  out.sensor_mask = track.sensor_mask;
  out.min_z_m = track.min_z_m;
  out.max_z_m = track.max_z_m;
  if (!x.allFinite() || !P.allFinite()) {
    ++counters_.not_finite;
    out.finite = false;  // no steps, no shape: contact for the decision, never dropped
    tracks_.push_back(out);
    return false;
  }
  out.tracked_velocity = x.tail<2>();
  out.velocity_sigma_mps = position_sigma(P.bottomRightCorner<2, 2>());
  out.moving = track.is_moving && !assume_stationary;
  out.velocity = out.moving ? Eigen::Vector2d(x.tail<2>()) : Eigen::Vector2d::Zero();

  const Eigen::Vector2d origin = x.head<2>();
  const std::size_t offsets_first = offsets_used_;
  const std::size_t cell_capacity = static_cast<std::size_t>(params_.max_shape_cells);
  double extent = 0.0;
  bool covering_disc = false;
  if (!footprint.empty() && offsets_used_ + footprint.size() <= cell_capacity) {
    for (const GridCell& c : footprint) {
      const Eigen::Vector2d offset =
          Eigen::Vector2d(geometry_.center_x(c.ix), geometry_.center_y(c.iy)) - origin;
      offsets_[offsets_used_++] = offset;
      extent = std::max(extent, offset.norm());
    }
  } else {
    // No footprint, or no room for it: one disc at the track position covering the footprint.
    for (const GridCell& c : footprint) {
      const Eigen::Vector2d offset =
          Eigen::Vector2d(geometry_.center_x(c.ix), geometry_.center_y(c.iy)) - origin;
      extent = std::max(extent, offset.norm());
    }
    if (!footprint.empty()) ++counters_.shape_overflow;
    covering_disc = true;
    offsets_[offsets_used_++] = Eigen::Vector2d::Zero();
  }
  const std::size_t offsets_count = offsets_used_ - offsets_first;
  // The covering disc adds the extent to every radius; real offsets carry it themselves.
  const double extra_radius = covering_disc ? extent : 0.0;
  out.shape_offsets =
      std::span<const Eigen::Vector2d>(offsets_).subspan(offsets_first, offsets_count);
  out.shape_extent_m = extent;

  const std::size_t steps_first = tracks_.size() * static_cast<std::size_t>(step_count_);
  PredictedStep* steps = steps_.data() + steps_first;
  const CvMatrix F = cv_transition(params_.step_s);
  const CvMatrix Q = piecewise_acceleration_noise(params_.step_s, params_.accel_sigma_mps2);
  for (int k = 0; k < step_count_; ++k) {
    PredictedStep& s = steps[k];
    s.t_s = k * params_.step_s;
    if (out.moving) {
      if (k > 0) {
        P = F * P * F.transpose() + Q;
        P = 0.5 * (P + P.transpose());
      }
      s.position = origin + out.velocity * s.t_s;  // direct, so no rounding drift over steps
    } else {
      s.position = origin;
    }
    s.covariance = P.topLeftCorner<2, 2>();
    s.sigma_m = position_sigma(s.covariance);
    s.radius_m = params_.enlargement_sigmas * s.sigma_m + cell_radius_m_ + extra_radius;
  }
  out.steps = std::span<const PredictedStep>(steps, static_cast<std::size_t>(step_count_));
  tracks_.push_back(out);
  return true;
}

void Predictor::predict(const Tracker& tracker, bool assume_stationary) {
  clear();
  for (const Track& t : tracker.tracks()) add(t, tracker.footprint(t), assume_stationary);
}

void Predictor::predict(const FusionCycle& cycle, bool assume_stationary) {
  clear();
  for (const Track& t : cycle.tracks()) add(t, cycle.footprint(t), assume_stationary);
}

}  // namespace safetrack
