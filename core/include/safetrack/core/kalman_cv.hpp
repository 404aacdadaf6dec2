#pragma once
// Constant-velocity Kalman filter for one planar track: state (x, y, vx, vy) in the robot base
// frame, the unknown acceleration as white process noise, position measurements, and the motion of
// the robot between two cycles applied to state and covariance.
//
//   predict  x' = F x,  P' = F P F^T + Q         F = [I dt*I; 0 I]
//            Q = q [dt^3/3 I, dt^2/2 I; dt^2/2 I, dt I]   (continuous white-noise acceleration)
//   standing x' = x,    P' = P + Q                (F = I: a coasting track that is not moving)
//   ego      p' = R^T (p - t),  v' = R^T v,  P' = A P A^T,  A = diag(R^T, R^T)
//   update   S = P_pp + R_z,  K = P H^T S^-1,  x' = x + K (z - p)
//            P' = (I - K H) P (I - K H)^T + K R_z K^T   (Joseph form), then symmetrised
//
// The velocity is the obstacle's motion over the ground, expressed in the current base frame: a
// wall has zero velocity however the robot drives. Every function works on fixed-size Eigen
// matrices and never allocates.
#include <Eigen/Core>
#include <cstdint>

#include "safetrack/core/param_archive.hpp"
#include "safetrack/core/types.hpp"

namespace safetrack {

using CvVector = Eigen::Matrix<double, 4, 1>;
using CvMatrix = Eigen::Matrix<double, 4, 4>;

struct KalmanCvParams {
  double accel_psd_m2ps3{0.5};          ///< spectral density q of the white acceleration [m^2/s^3]
  double init_velocity_sigma_mps{1.5};  ///< velocity standard deviation of a new track [m/s]
  double measurement_sigma_m{0.10};     ///< position noise of a shape centroid [m]
  double spread_gain{0.05};  ///< share of the shape's spatial covariance added to the noise [1]

  template <typename Archive>
  void serialize(Archive& a) {
    a("accel_psd_m2ps3", accel_psd_m2ps3, Bounds{0.0, 100.0, Bounds::kOpenMin},
      "spectral density of the white-noise acceleration of the constant-velocity model "
      "[m^2/s^3]");
    a("init_velocity_sigma_mps", init_velocity_sigma_mps, Bounds{0.0, 20.0, Bounds::kOpenMin},
      "velocity standard deviation of a new track [m/s]");
    a("measurement_sigma_m", measurement_sigma_m, Bounds{0.0, 2.0, Bounds::kOpenMin},
      "position noise of a measured shape centroid, on top of the cell quantisation [m]");
    a("spread_gain", spread_gain, Bounds{0.0, 1.0},
      "share of a shape's spatial covariance added to its measurement noise: the centroid of a "
      "large, partly visible object moves as its visible part changes [1]");
  }
};

/// State and covariance of one track.
struct CvState {
  CvVector x{CvVector::Zero()};      ///< (x, y, vx, vy) [m, m, m/s, m/s]
  CvMatrix P{CvMatrix::Identity()};  ///< [m^2, m^2/s, m^2/s^2]
};

enum class KalmanStatus : std::uint8_t {
  kOk = 0,
  kInvalidDt,     ///< dt not finite or not > 0: nothing changed
  kInvalidInput,  ///< measurement or its covariance not finite, or S not positive definite
  kNotFinite,     ///< the result was not finite: nothing changed, the caller resets the track
};

/// A track at a measured position with unknown velocity (zero, with init_velocity_sigma_mps).
CvState cv_init(const Eigen::Vector2d& z, const Eigen::Matrix2d& R, double velocity_sigma_mps);

CvMatrix cv_transition(double dt_s);
CvMatrix cv_process_noise(double dt_s, double accel_psd_m2ps3);

/// Constant-velocity prediction over dt_s.
/// @return kInvalidDt, with the state unchanged, when dt_s is not finite or not > 0.
KalmanStatus cv_predict(CvState& s, double dt_s, double accel_psd_m2ps3);

/// Prediction of an object that stands (the model the Predictor uses for a track that is not
/// moving, prediction.hpp): x' = x, P' = P + Q. The position is held, the velocity estimate is
/// kept but not integrated, so its uncertainty does not flow into the position; the process
/// noise Q is that of cv_predict.
/// @return kInvalidDt, with the state unchanged, when dt_s is not finite or not > 0.
KalmanStatus cv_predict_standing(CvState& s, double dt_s, double accel_psd_m2ps3);

/// Moves a state of the previous base frame into the current one. `T_prev_curr` is the pose of
/// the current base frame in the previous one (the robot's motion since the last cycle).
void cv_ego_motion(CvState& s, const Pose2D& T_prev_curr);

/// Measurement noise of a shape centroid: (sigma^2 + res^2 / 12) I + spread_gain * spread, where
/// res^2 / 12 is the variance of a uniform position within one cell and `spread` the covariance
/// of the shape's cell centres.
Eigen::Matrix2d cv_measurement_covariance(const KalmanCvParams& p, const Eigen::Matrix2d& spread,
                                          double resolution_m);

/// Innovation covariance of a position measurement with noise R: P_pp + R.
Eigen::Matrix2d cv_innovation_covariance(const CvState& s, const Eigen::Matrix2d& R);

/// Joseph-form position update, symmetrised.
/// @return kInvalidInput (unchanged) for a non-finite z or R or a singular S; kNotFinite
///         (unchanged) when the result is not finite; kOk otherwise.
KalmanStatus cv_update(CvState& s, const Eigen::Vector2d& z, const Eigen::Matrix2d& R);

bool cv_is_finite(const CvState& s);
/// Symmetric within `tolerance` (relative to the largest entry) and Cholesky-factorisable.
bool is_symmetric_positive_definite(const CvMatrix& P, double tolerance = 1e-9);

/// Largest eigenvalue of a symmetric 2x2 matrix (closed form).
double largest_eigenvalue(const Eigen::Matrix2d& m);

}  // namespace safetrack
