#pragma once
// Extrinsic calibration of one depth camera with the robot's own arm as the target (issue 14).
//
// Input: for each arm pose ("view") the temporal median of the depth frames taken there and the
// link poses of forward kinematics at the joint angles measured there, plus the rough guess of
// the camera pose relative to its mount link (camera_frame.hpp). Method:
//   1. Reference: the target links' model rendered from the current estimate (only what the
//      camera would see, so hidden surfaces do not pull), back-projected, per view.
//   2. Sensor: each view's median frame back-projected (optical frame), cropped to the points
//      within crop radius of that view's reference, voxel-downsampled; views aggregated.
//   3. Registration sensor -> reference (GICP, or plain ICP), both in the estimate's optical
//      frame: T_calib = T_initial * T_align. Then 1-3 again from the new estimate with the
//      smaller radii of `schedule` (visibility and crop follow the estimate).
//   4. Metrics: RMS and fitness, the geometry's conditioning (point-to-plane information
//      matrix, rotation scaled by the cloud's radius), a per-axis sigma from that Hessian, the
//      leave-one-view-out spread, and a pose-diversity measure.
//   5. Refusals (result.accepted false, reason names the bound): too few arm points,
//      ill-conditioned geometry, leave-one-out spread above its bound, result too far from the
//      initial guess, registration not converged.
// Pure apart from the clock read for `seconds`; allocates freely (a start-up/tool path).
#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "safetrack/core/robot_model.hpp"
#include "safetrack/depth/self_filter.hpp"

namespace safetrack::calibration {

enum class Registration : std::uint8_t { kGicp, kIcp };

struct CalibrationParams {
  Registration method{Registration::kGicp};
  /// Crop radius and maximum correspondence distance of each outer round [m]: the first
  /// covers the initial guess's error at the arm's distance, the last the noise.
  std::vector<double> schedule_m{0.30, 0.15, 0.08, 0.04, 0.02};
  int max_iterations{60};   ///< per registration
  double voxel_m{0.006};    ///< sensor and reference clouds downsampled to this
  int reference_stride{2};  ///< reference rendered every n-th pixel and row
  double min_depth_m{0.4};  ///< nearer and farther readings are not used
  double max_depth_m{4.0};
  /// Refused below: too few arm points (depth pixels within the round radius of the model).
  std::size_t min_arm_pixels{3000};
  double min_conditioning{0.01};        ///< refused below: ill-conditioned geometry
  double max_loo_translation_m{0.005};  ///< refused above: leave-one-out spread
  double max_loo_rotation_deg{0.5};
  double max_correction_m{0.2};  ///< refused above: result this far from the initial guess
  double max_correction_deg{20.0};
  bool leave_one_out{true};  ///< the leave-one-pose-out check (needs >= 3 views)
  /// Fewer than 3 views cannot be judged by the spread: refused unless this is false (then
  /// only the Hessian's uncertainty is reported).
  bool require_leave_one_out{true};
};

/// One arm pose: the median depth frame [mm] and forward kinematics at its measured joints.
struct CalibrationView {
  std::vector<std::uint16_t> depth_mm;
  std::vector<Eigen::Isometry3d> link_poses;
};

struct CalibrationProblem {
  const robot::RobotModel* model{nullptr};
  depth::CameraIntrinsics intrinsics{};
  std::size_t mount_link{0};  ///< camera pose is relative to this link (camera_frame.hpp)
  Eigen::Isometry3d mount_T_camera_initial{Eigen::Isometry3d::Identity()};
  /// By link index: the links rendered as the reference (empty = target_links_for(mount_link)).
  std::vector<bool> target_links;
};

/// The default target: every link except the camera's own mount chain (`mount_link` and the
/// links between it and the root that a joint moves: its pan/tilt housing, which the camera does
/// not see and which an estimate inside it would see from inside). The arm is what the camera
/// is shown; whatever else of the robot is in view is modelled too rather than an outlier.
std::vector<bool> target_links_for(const robot::RobotModel& model, std::size_t mount_link);

/// Per-axis figures: translation x, y, z [m] and rotation about x, y, z [rad], in the result's
/// optical frame (x right, y down, z along the viewing axis).
using AxisValues = std::array<double, 6>;

struct CalibrationResult {
  bool accepted{false};
  std::string reason;  ///< why refused; empty when accepted
  Eigen::Isometry3d mount_T_camera{Eigen::Isometry3d::Identity()};
  Eigen::Isometry3d align{Eigen::Isometry3d::Identity()};  ///< T_initial^-1 * T_calib
  bool converged{false};
  double rms_m{0.0};    ///< RMS nearest-reference distance of the matched sensor points
  double fitness{0.0};  ///< fraction of the cropped sensor points matched within the last radius
  std::size_t sensor_pixels{0};     ///< depth pixels within the last radius of the model
  std::size_t sensor_points{0};     ///< ... the same, downsampled (what was registered)
  std::size_t reference_points{0};  ///< aggregated, downsampled
  std::vector<std::size_t> sensor_points_per_view;
  double conditioning{0.0};    ///< smallest / largest eigenvalue of the scaled information matrix
  AxisValues hessian_sigma{};  ///< sqrt(diag(H^-1)) * point-to-plane residual sigma
  bool have_leave_one_out{false};
  AxisValues loo_spread{};  ///< largest deviation of a leave-one-view-out result from the result
  double pose_diversity_m{0.0};  ///< RMS distance of the views' arm centroids from their mean
  double seconds{0.0};           ///< computation time (thread CPU time)
};

/// Progress lines for the terminal (e.g. "round 2/3: GICP 812 -> 940 points, rms 3.1 mm").
using ProgressSink = std::function<void(const std::string&)>;

CalibrationResult calibrate(const CalibrationProblem& problem,
                            std::span<const CalibrationView> views, const CalibrationParams& params,
                            const ProgressSink& progress = {});

/// The visible reference cloud of one view: target-link surface points the camera at
/// base_T_camera would see (occlusion by the whole robot included), in the camera's optical
/// frame, every `stride`-th pixel.
std::vector<Eigen::Vector3f> visible_reference_cloud(const robot::RobotModel& model,
                                                     std::span<const Eigen::Isometry3d> link_poses,
                                                     const std::vector<bool>& target_links,
                                                     const Eigen::Isometry3d& base_T_camera,
                                                     const depth::CameraIntrinsics& intrinsics,
                                                     int stride, double max_range_m);

/// A depth frame's valid readings in [min_depth_m, max_depth_m], back-projected (optical frame).
std::vector<Eigen::Vector3f> back_project(std::span<const std::uint16_t> depth_mm,
                                          const depth::CameraIntrinsics& intrinsics,
                                          double min_depth_m, double max_depth_m);

}  // namespace safetrack::calibration
