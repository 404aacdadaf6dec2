#pragma once
// Planar rigid transforms. T_a_b maps points of frame b into frame a.
#include <cmath>
#include <numbers>

#include "safetrack/core/types.hpp"

namespace safetrack {

inline double wrap_angle(double a) {
  return std::remainder(a, 2.0 * std::numbers::pi);
}

/// T_a_c = T_a_b * T_b_c
inline Pose2D compose(const Pose2D& T_a_b, const Pose2D& T_b_c) {
  const double c = std::cos(T_a_b.yaw_rad);
  const double s = std::sin(T_a_b.yaw_rad);
  return {T_a_b.x_m + c * T_b_c.x_m - s * T_b_c.y_m, T_a_b.y_m + s * T_b_c.x_m + c * T_b_c.y_m,
          wrap_angle(T_a_b.yaw_rad + T_b_c.yaw_rad)};
}

/// T_b_a from T_a_b
inline Pose2D inverse(const Pose2D& T_a_b) {
  const double c = std::cos(T_a_b.yaw_rad);
  const double s = std::sin(T_a_b.yaw_rad);
  return {-c * T_a_b.x_m - s * T_a_b.y_m, s * T_a_b.x_m - c * T_a_b.y_m,
          wrap_angle(-T_a_b.yaw_rad)};
}

/// Motion of the base between two odometry poses: T_prev_curr = T_odom_prev^-1 * T_odom_curr.
inline Pose2D relative_motion(const Pose2D& T_odom_prev, const Pose2D& T_odom_curr) {
  return compose(inverse(T_odom_prev), T_odom_curr);
}

}  // namespace safetrack
