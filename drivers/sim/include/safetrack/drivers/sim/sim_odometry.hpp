#pragma once
// Simulated wheel odometry: the simulated robot's true motion with the errors of a real odometry,
// integrated in small steps. Each step's true motion (translation and rotation) gets Gaussian
// errors whose variance grows with the distance travelled and the angle turned (a random walk),
// so the drift after a path does not depend on the step size. A robot standing still does not
// drift. Deterministic for a seed. It follows world.robot_pose(t), so in a closed-loop world the
// robot's closed-loop motion (ask for times the world has been advanced to).
#include <cstdint>
#include <random>

#include "safetrack/core/pose2d.hpp"
#include "safetrack/drivers/sim/sim_world.hpp"

namespace safetrack::sim {

struct OdometryNoiseParams {
  /// Standard deviation of the position error after 1 m travelled, per axis [m / sqrt(m)].
  double translation_sigma_m_per_sqrt_m{0.01};
  /// Standard deviation of the heading error after turning 1 rad [rad / sqrt(rad)].
  double yaw_sigma_rad_per_sqrt_rad{0.01};
  /// Standard deviation of the heading error after 1 m travelled (wheel slip) [rad / sqrt(m)].
  double yaw_sigma_rad_per_sqrt_m{0.005};
  double step_s{0.01};  ///< integration step [s]
};

class SimOdometry {
 public:
  /// @note Allocates nothing; pose() never allocates.
  SimOdometry(const SimWorld& world, const OdometryNoiseParams& params, std::uint64_t seed);

  /// The odometry pose T_odom_base at scenario time t >= 0. The odometry frame is the world frame
  /// at t = 0 (with zero noise, pose(t) == world.robot_pose(t)). Increasing times cost the steps
  /// since the last call; an earlier time restarts the integration from 0 with the same seed, so
  /// the same (seed, t) always gives the same pose.
  Pose2D pose(double t_s);

 private:
  void restart();

  const SimWorld& world_;
  OdometryNoiseParams params_;
  std::uint64_t seed_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
  std::int64_t step_{0};  ///< steps integrated so far
  Pose2D odom_;           ///< odometry pose after step_ steps
};

}  // namespace safetrack::sim
