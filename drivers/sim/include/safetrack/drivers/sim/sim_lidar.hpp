#pragma once
// A simulated planar lidar: ray-casts the SimWorld at the sensor's mounting pose and returns the
// hits as obstacle points in the robot base frame, like a real driver after preprocessing.
#include <random>
#include <vector>

#include "safetrack/drivers/sensor_driver.hpp"
#include "safetrack/drivers/sim/sim_world.hpp"

namespace safetrack::sim {

struct LidarMount {
  double x_m{0.0};
  double y_m{0.0};
  double z_m{0.2};
  double yaw_rad{0.0};
};

struct SimLidarParams {
  double fov_rad{4.712389};  ///< 270 degrees
  int beams{541};
  double max_range_m{20.0};
  double range_noise_m{0.01};  ///< standard deviation of Gaussian range noise
};

class SimLidar final : public drivers::SensorDriver {
 public:
  /// `epoch_ns` is the monotonic time at scenario time 0.
  /// @note Allocates its buffers here; acquire() does not allocate.
  SimLidar(const SimWorld& world, const LidarMount& mount, const SimLidarParams& params,
           MonoTimeNs epoch_ns, std::uint64_t seed);

  SensorKind kind() const override { return SensorKind::kLidar2D; }
  drivers::AcquireResult acquire(MonoTimeNs now_ns, std::span<ObstaclePoint> out) override;
  drivers::DriverCounters counters() const override { return counters_; }

  /// The scan at scenario time t as points in the base frame: what acquire() uses.
  std::size_t scan(double t_s, std::span<ObstaclePoint> out, bool* truncated);

  /// The raw scan at scenario time t as a real device measures it: one range per beam [m],
  /// beam i at angle -fov/2 + i * fov/(beams-1) in the sensor frame, +inf where nothing was hit
  /// within max range. For the protocol emulators, which encode these as device telegrams.
  /// @return the number of beams written (min(beams, out.size())).
  std::size_t ranges(double t_s, std::span<float> out);

  const SimLidarParams& params() const { return params_; }

 private:
  const SimWorld& world_;
  LidarMount mount_;
  SimLidarParams params_;
  MonoTimeNs epoch_ns_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> noise_;
  std::vector<Shape> shapes_;
  drivers::DriverCounters counters_;
};

}  // namespace safetrack::sim
