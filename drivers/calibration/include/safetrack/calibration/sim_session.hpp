#pragma once
// A calibration session on the simulated robot: the camera at its true mount (relative to its
// mount link, so it follows its pan/tilt joints), the arm driven to each pose, frames rendered
// with the depth simulator's Kinect-like noise (a new noise draw per frame), their temporal
// median as the view. What the tool, the evaluation and the tests feed calibrate() with when no
// real arm and camera are used.
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Geometry>

#include "safetrack/calibration/calibration.hpp"
#include "safetrack/calibration/camera_frame.hpp"
#include "safetrack/core/expected.hpp"
#include "safetrack/core/robot_model.hpp"
#include "safetrack/depth/depth_sim.hpp"
#include "safetrack/depth/self_filter.hpp"

namespace safetrack::calibration {

/// Joint positions by name (the arm and the camera's pan/tilt joints; others stay 0).
using NamedPose = std::vector<std::pair<std::string, double>>;

struct SimCamera {
  CameraFrame frame;
  Eigen::Isometry3d mount_T_camera_true{Eigen::Isometry3d::Identity()};
  depth::CameraIntrinsics intrinsics{};
};

struct SimSessionOptions {
  int frames_per_pose{5};
  double noise_sigma_1m{0.0015};  ///< Kinect-like: sigma = this * z^2 [m at 1 m]
  std::uint32_t seed{1};
};

/// The simulated camera whose true pose at the home pose (all joints 0) is `home_mount` (the
/// config's mount form): found on its URDF pan/tilt chain when the URDF has a frame there.
SimCamera make_sim_camera(const robot::RobotModel& model, const MountPose& home_mount,
                          const depth::CameraIntrinsics& intrinsics);

/// `truth` moved by `translation_m` in a random direction and turned by `rotation_deg` about a
/// random axis through the camera (seeded); with `up_to`, magnitudes uniform in [0, bound].
Eigen::Isometry3d perturbed_mount(const Eigen::Isometry3d& truth, std::uint32_t seed,
                                  double translation_m, double rotation_deg, bool up_to);

/// Joint positions by joint index for `pose` (others 0); error names the joint.
Expected<std::vector<double>, std::string> joint_positions(const robot::RobotModel& model,
                                                           const NamedPose& pose);

/// The demo robot's poses for a camera: the arm held into the view of the camera at the rear
/// left (camera chain joints named camera_rear_left_*), mirrored for a camera whose optical frame
/// name contains "right". `validation`: the other poses, for the pixels-left metric.
std::vector<NamedPose> demo_poses(const CameraFrame& camera, bool validation);

/// One rendered frame at `q` from the camera's true pose, with its truth labels.
struct SimFrame {
  std::vector<std::uint16_t> depth_mm;
  std::vector<depth::TruthLabel> truth;
  std::vector<Eigen::Isometry3d> link_poses;
};
SimFrame render_frame(const robot::RobotModel& model, const SimCamera& camera,
                      const std::vector<double>& q, double noise_sigma_1m, std::uint32_t seed);

/// frames_per_pose frames at `q`, their temporal median and the link poses at `q`.
CalibrationView simulate_view(const robot::RobotModel& model, const SimCamera& camera,
                              const std::vector<double>& q, const SimSessionOptions& options,
                              std::uint32_t pose_index);

/// Views at each of `poses` (pose k of n reported to `progress`); error names a bad pose.
Expected<std::vector<CalibrationView>, std::string> simulate_views(
    const robot::RobotModel& model, const SimCamera& camera, const std::vector<NamedPose>& poses,
    const SimSessionOptions& options, const ProgressSink& progress = {});

/// Robot pixels (truth) of `frame` that the self-filter, placing the camera at
/// mount_T_camera_used, does not remove.
std::size_t robot_pixels_left(const robot::RobotModel& model, const SimCamera& camera,
                              const SimFrame& frame, const Eigen::Isometry3d& mount_T_camera_used,
                              const depth::SelfFilterParams& filter);

/// The paper's metric: robot pixels left by the self-filter at `poses`, summed, with the camera
/// placed at each of `mounts` (e.g. initial guess, calibrated, true). One noisy frame per pose.
Expected<std::vector<std::size_t>, std::string> validation_pixels_left(
    const robot::RobotModel& model, const SimCamera& camera, const std::vector<NamedPose>& poses,
    const std::vector<Eigen::Isometry3d>& mounts, const depth::SelfFilterParams& filter,
    const SimSessionOptions& options);

}  // namespace safetrack::calibration
