#pragma once
// Plain data shared by every room: what a sensor batch carries, what a track is. All types here
// are trivially copyable so that they can travel through shared-memory rings unchanged.
#include <array>
#include <cstdint>
#include <limits>
#include <type_traits>

namespace safetrack {

/// Nanoseconds of CLOCK_MONOTONIC on the host. Every stamp in safetrack is of this clock.
using MonoTimeNs = std::int64_t;

enum class SensorKind : std::uint8_t {
  kLidar2D = 0,  ///< planar scanner near the floor: points with z = mounting height
  kDepth3D = 1,  ///< depth camera: points with real heights
};

/// Planar pose of frame B in frame A: p_A = R(yaw) p_B + (x, y).
struct Pose2D {
  double x_m{0.0};
  double y_m{0.0};
  double yaw_rad{0.0};
};

/// Planar velocity of the robot base, expressed in the base frame.
struct Twist2D {
  double vx_mps{0.0};
  double vy_mps{0.0};
  double wz_radps{0.0};
};

/// One obstacle point in the robot (base) frame.
struct ObstaclePoint {
  float x_m{0.0F};
  float y_m{0.0F};
  float z_m{0.0F};
};

/// Header of one sensor batch as it travels through a ring slot; `point_count` points follow it.
struct BatchHeader {
  std::uint64_t sequence{0};      ///< per-sensor counter, gaps mean dropped batches
  MonoTimeNs stamp_ns{0};         ///< host monotonic time of the first measurement
  std::uint32_t point_count{0};   ///< number of ObstaclePoint following the header
  std::uint16_t sensor_index{0};  ///< index into the configured sensor list
  SensorKind kind{SensorKind::kLidar2D};
  std::uint8_t reserved{0};
  /// Depth cameras: smallest 3D distance from the arm's links to an obstacle point of this
  /// frame; NaN: not computed, +inf: nothing within range [m].
  float close_range_m{std::numeric_limits<float>::quiet_NaN()};
  /// Depth cameras: robot pixels of this frame that do not fit the robot model (left within the
  /// self-filter's residual band just outside its padding, or removed but farther off the model's
  /// surface than its fit tolerance), and the robot pixels in view (removed, or left in that
  /// band): the run-time calibration check's evidence. 0 for other sensors and without a robot
  /// model [pixels].
  std::uint32_t robot_misfit_pixels{0};
  std::uint32_t robot_pixels{0};
  std::uint32_t reserved2{0};
  /// Host monotonic kernel receive time of the socket read that completed this batch's
  /// telegram (frame); 0 when the device has no socket (simulated) [ns].
  MonoTimeNs received_ns{0};
  /// Host monotonic time the sensor thread committed the batch to its ring [ns].
  MonoTimeNs committed_ns{0};
};

static_assert(std::is_trivially_copyable_v<ObstaclePoint>);
static_assert(std::is_trivially_copyable_v<BatchHeader>);
static_assert(sizeof(BatchHeader) % alignof(ObstaclePoint) == 0);

/// Largest number of sensors one daemon fuses; bounds per-cell feature arrays.
inline constexpr std::size_t kMaxSensors = 8;

/// Bytes a batch of `points` points needs in a ring slot.
constexpr std::size_t batch_bytes(std::size_t points) {
  return sizeof(BatchHeader) + points * sizeof(ObstaclePoint);
}

}  // namespace safetrack
