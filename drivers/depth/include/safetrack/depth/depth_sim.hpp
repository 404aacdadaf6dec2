#pragma once
// Simulated depth frames with per-pixel ground truth, for tests and benchmarks of the depth
// preprocessing: ray-casts the robot's exact collision geometry (meshes triangle by triangle, not
// their bounding boxes), obstacle boxes and cylinders, and the floor (z = 0 of the base frame).
// Depth is z along the optical axis in millimetres, 0 where nothing is hit within max_range_m;
// optional Kinect-like noise (sigma = noise_sigma_1m * z^2) before rounding to millimetres.
// Slow (every primitive for every pixel): not for the real-time path.
#include <cstdint>
#include <span>
#include <vector>

#include <Eigen/Geometry>

#include "safetrack/core/robot_model.hpp"
#include "safetrack/depth/self_filter.hpp"

namespace safetrack::depth {

enum class TruthLabel : std::uint8_t { kNoReturn = 0, kBackground, kRobot, kObstacle };

struct SimObstacle {
  enum class Kind : std::uint8_t { kBox, kCylinder };
  Kind kind{Kind::kBox};
  Eigen::Isometry3d pose{Eigen::Isometry3d::Identity()};  ///< centre, in the base frame
  Eigen::Vector3d size{Eigen::Vector3d::Ones()};  ///< box: edges; cylinder: (2r, 2r, height)
};

struct DepthSimOptions {
  double max_range_m{8.0};
  double noise_sigma_1m{0.0};  ///< depth noise sigma at 1 m [m]; grows with z^2
  std::uint32_t seed{1};
  bool floor{true};
};

/// Renders one frame. `depth_mm` and `labels` must have width x height entries.
void render_depth(const robot::RobotModel& model, std::span<const Eigen::Isometry3d> link_poses,
                  const Eigen::Isometry3d& base_T_camera, const CameraIntrinsics& intrinsics,
                  std::span<const SimObstacle> obstacles, const DepthSimOptions& options,
                  std::span<std::uint16_t> depth_mm, std::span<TruthLabel> labels);

/// The robot alone, as a model to compare measurements with (calibration's visible reference):
/// every `stride`-th pixel of every `stride`-th row is cast, no noise, no floor, no obstacles.
/// `depth_m` (z along the optical axis, 0 = no hit within max_range_m) and `link` (index of the
/// link hit, -1 = none) get ceil(width / stride) x ceil(height / stride) entries, row-major.
/// Only links with `rendered_links[link]` true are cast (empty = every link): a camera estimate
/// that lies inside its own housing must not see that housing from inside.
/// @return false (nothing written) if a span or `link_poses` has the wrong size or stride < 1.
bool render_robot_links(const robot::RobotModel& model,
                        std::span<const Eigen::Isometry3d> link_poses,
                        const Eigen::Isometry3d& base_T_camera, const CameraIntrinsics& intrinsics,
                        int stride, double max_range_m, std::span<float> depth_m,
                        std::span<std::int32_t> link, const std::vector<bool>& rendered_links = {});

/// Truth-based score of a self-filter's labels.
struct FilterScore {
  std::size_t robot_pixels{0};      ///< truth robot pixels with a reading in range
  std::size_t robot_left{0};        ///< ... of which not classified kRobot
  std::size_t obstacle_pixels{0};   ///< truth obstacle pixels with a reading in range
  std::size_t obstacle_removed{0};  ///< ... of which classified kRobot
  double robot_left_fraction() const {
    return robot_pixels ? static_cast<double>(robot_left) / static_cast<double>(robot_pixels) : 0.0;
  }
  double obstacle_removed_fraction() const {
    return obstacle_pixels
               ? static_cast<double>(obstacle_removed) / static_cast<double>(obstacle_pixels)
               : 0.0;
  }
};

/// Pixels classified kInvalid or kOutOfRange are left out of both counts.
FilterScore score_filter(std::span<const TruthLabel> truth, std::span<const PixelClass> classes);

}  // namespace safetrack::depth
