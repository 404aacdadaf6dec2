#include "safetrack/core/kalman_cv.hpp"

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>

namespace safetrack {

CvState cv_init(const Eigen::Vector2d& z, const Eigen::Matrix2d& R, double velocity_sigma_mps) {
  CvState s;
  s.x << z.x(), z.y(), 0.0, 0.0;
  s.P.setZero();
  s.P.topLeftCorner<2, 2>() = 0.5 * (R + R.transpose());
  s.P.bottomRightCorner<2, 2>() =
      velocity_sigma_mps * velocity_sigma_mps * Eigen::Matrix2d::Identity();
  return s;
}

CvMatrix cv_transition(double dt_s) {
  CvMatrix F = CvMatrix::Identity();
  F(0, 2) = dt_s;
  F(1, 3) = dt_s;
  return F;
}

CvMatrix cv_process_noise(double dt_s, double accel_psd_m2ps3) {
  const double q = accel_psd_m2ps3;
  const double dt2 = dt_s * dt_s;
  const double pp = q * dt2 * dt_s / 3.0;
  const double pv = q * dt2 / 2.0;
  const double vv = q * dt_s;
  CvMatrix Q = CvMatrix::Zero();
  Q(0, 0) = Q(1, 1) = pp;
  Q(0, 2) = Q(2, 0) = Q(1, 3) = Q(3, 1) = pv;
  Q(2, 2) = Q(3, 3) = vv;
  return Q;
}

KalmanStatus cv_predict(CvState& s, double dt_s, double accel_psd_m2ps3) {
  if (!std::isfinite(dt_s) || !(dt_s > 0.0)) return KalmanStatus::kInvalidDt;
  const CvMatrix F = cv_transition(dt_s);
  CvState next;
  next.x = F * s.x;
  next.P = F * s.P * F.transpose() + cv_process_noise(dt_s, accel_psd_m2ps3);
  next.P = 0.5 * (next.P + next.P.transpose());
  if (!cv_is_finite(next)) return KalmanStatus::kNotFinite;
  s = next;
  return KalmanStatus::kOk;
}

KalmanStatus cv_predict_standing(CvState& s, double dt_s, double accel_psd_m2ps3) {
  if (!std::isfinite(dt_s) || !(dt_s > 0.0)) return KalmanStatus::kInvalidDt;
  CvState next;
  next.x = s.x;  // F = I: the position is held, the velocity kept but not integrated
  next.P = s.P + cv_process_noise(dt_s, accel_psd_m2ps3);
  next.P = 0.5 * (next.P + next.P.transpose());
  if (!cv_is_finite(next)) return KalmanStatus::kNotFinite;
  s = next;
  return KalmanStatus::kOk;
}

void cv_ego_motion(CvState& s, const Pose2D& T_prev_curr) {
  const double c = std::cos(T_prev_curr.yaw_rad);
  const double sn = std::sin(T_prev_curr.yaw_rad);
  Eigen::Matrix2d Rt;  // R(yaw)^T: previous-frame vectors into the current frame
  Rt << c, sn, -sn, c;
  const Eigen::Vector2d t(T_prev_curr.x_m, T_prev_curr.y_m);
  CvMatrix A = CvMatrix::Zero();
  A.topLeftCorner<2, 2>() = Rt;
  A.bottomRightCorner<2, 2>() = Rt;
  const Eigen::Vector2d p = Rt * (s.x.head<2>() - t);
  const Eigen::Vector2d v = Rt * s.x.tail<2>();
  s.x << p, v;
  s.P = A * s.P * A.transpose();
  s.P = 0.5 * (s.P + s.P.transpose());
}

Eigen::Matrix2d cv_measurement_covariance(const KalmanCvParams& p, const Eigen::Matrix2d& spread,
                                          double resolution_m) {
  const double base =
      p.measurement_sigma_m * p.measurement_sigma_m + resolution_m * resolution_m / 12.0;
  Eigen::Matrix2d R = base * Eigen::Matrix2d::Identity() + p.spread_gain * spread;
  return 0.5 * (R + R.transpose());
}

Eigen::Matrix2d cv_innovation_covariance(const CvState& s, const Eigen::Matrix2d& R) {
  const Eigen::Matrix2d S = s.P.topLeftCorner<2, 2>() + R;
  return 0.5 * (S + S.transpose());
}

KalmanStatus cv_update(CvState& s, const Eigen::Vector2d& z, const Eigen::Matrix2d& R) {
  if (!z.allFinite() || !R.allFinite()) return KalmanStatus::kInvalidInput;
  const Eigen::Matrix2d S = cv_innovation_covariance(s, R);
  const double det = S.determinant();
  if (!std::isfinite(det) || !(det > 0.0) || !(S(0, 0) > 0.0)) return KalmanStatus::kInvalidInput;
  const Eigen::Matrix2d S_inv = S.inverse();
  const Eigen::Matrix<double, 4, 2> K = s.P.leftCols<2>() * S_inv;  // P H^T S^-1
  CvMatrix IKH = CvMatrix::Identity();
  IKH.leftCols<2>() -= K;  // I - K H with H = [I 0]
  CvState next;
  next.x = s.x + K * (z - s.x.head<2>());
  next.P = IKH * s.P * IKH.transpose() + K * R * K.transpose();
  next.P = 0.5 * (next.P + next.P.transpose());
  if (!cv_is_finite(next)) return KalmanStatus::kNotFinite;
  s = next;
  return KalmanStatus::kOk;
}

bool cv_is_finite(const CvState& s) {
  return s.x.allFinite() && s.P.allFinite();
}

bool is_symmetric_positive_definite(const CvMatrix& P, double tolerance) {
  if (!P.allFinite()) return false;
  const double scale = std::max(P.cwiseAbs().maxCoeff(), 1e-300);
  if ((P - P.transpose()).cwiseAbs().maxCoeff() > tolerance * scale) return false;
  Eigen::LLT<CvMatrix> llt(P);
  return llt.info() == Eigen::Success;
}

double largest_eigenvalue(const Eigen::Matrix2d& m) {
  const double a = m(0, 0);
  const double d = m(1, 1);
  const double b = 0.5 * (m(0, 1) + m(1, 0));
  const double half_trace = 0.5 * (a + d);
  const double half_diff = 0.5 * (a - d);
  return half_trace + std::sqrt(half_diff * half_diff + b * b);
}

}  // namespace safetrack
