#include "safetrack/drivers/sim/sim_odometry.hpp"

#include <algorithm>
#include <cmath>

namespace safetrack::sim {

SimOdometry::SimOdometry(const SimWorld& world, const OdometryNoiseParams& params,
                         std::uint64_t seed)
    : world_(world), params_(params), seed_(seed) {
  if (!(params_.step_s > 0.0)) params_.step_s = 0.01;
  restart();
}

void SimOdometry::restart() {
  rng_.seed(seed_);
  normal_.reset();
  step_ = 0;
  odom_ = world_.robot_pose(0.0);
}

Pose2D SimOdometry::pose(double t_s) {
  t_s = std::max(t_s, 0.0);
  const double h = params_.step_s;
  const auto whole = static_cast<std::int64_t>(std::floor(t_s / h));
  if (whole < step_) restart();
  const OdometryNoiseParams& p = params_;
  while (step_ < whole) {
    const double t0 = static_cast<double>(step_) * h;
    const Pose2D delta = relative_motion(world_.robot_pose(t0), world_.robot_pose(t0 + h));
    const double trans = std::hypot(delta.x_m, delta.y_m);
    const double rot = std::abs(delta.yaw_rad);
    Pose2D noisy = delta;
    if (trans > 0.0 || rot > 0.0) {
      const double st = p.translation_sigma_m_per_sqrt_m * std::sqrt(trans);
      const double sr =
          std::sqrt(p.yaw_sigma_rad_per_sqrt_rad * p.yaw_sigma_rad_per_sqrt_rad * rot +
                    p.yaw_sigma_rad_per_sqrt_m * p.yaw_sigma_rad_per_sqrt_m * trans);
      noisy.x_m += st * normal_(rng_);
      noisy.y_m += st * normal_(rng_);
      noisy.yaw_rad += sr * normal_(rng_);
    }
    odom_ = compose(odom_, noisy);
    ++step_;
  }
  // The rest of the way to t, without noise (shorter than one step).
  const double t_whole = static_cast<double>(step_) * h;
  if (t_s > t_whole) {
    return compose(odom_, relative_motion(world_.robot_pose(t_whole), world_.robot_pose(t_s)));
  }
  return odom_;
}

}  // namespace safetrack::sim
