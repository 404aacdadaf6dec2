#pragma once
// Where a depth camera's pose lives: the URDF link its optical frame is rigidly fixed to (the
// child of the last movable joint of its pan/tilt chain, the base when it has none), and the
// config's own mount form (sensor `mount` x_m, y_m, z_m, yaw_deg plus kinect.pitch_deg; a roll
// the config cannot say is carried separately so that it is reported, not lost).
#include <cstddef>
#include <string>

#include <Eigen/Geometry>

#include "safetrack/core/robot_model.hpp"

namespace safetrack::calibration {

/// The link `link` is rigidly attached to: up through fixed joints to the child of the first
/// movable joint, or the root.
std::size_t rigid_mount_link(const robot::RobotModel& model, std::size_t link);

struct CameraFrame {
  std::size_t mount_link{0};  ///< the calibrated pose is relative to this link
  int optical_link{-1};       ///< the URDF's frame for this camera, -1 = none in the URDF
  std::string mount_link_name;
  std::string optical_link_name;  ///< empty without one
};

/// The URDF link frame nearest to `base_T_camera_home` (the camera's pose at the home pose, all
/// joints 0), if one lies within `max_distance_m` and `max_angle_rad`; its mount link. Without
/// such a frame the camera is taken as fixed to the root link.
CameraFrame find_camera_frame(const robot::RobotModel& model,
                              const Eigen::Isometry3d& base_T_camera_home,
                              double max_distance_m = 0.05, double max_angle_rad = 0.2);

/// A camera pose in the config's form: base_T_optical = T(x, y, z) Rz(yaw) Ry(pitch) Rx(roll)
/// body_R_optical, body frame x forward, y left, z up; positive pitch looks down.
struct MountPose {
  double x_m{0.0};
  double y_m{0.0};
  double z_m{0.0};
  double yaw_deg{0.0};
  double pitch_deg{0.0};
  double roll_deg{0.0};
};

Eigen::Isometry3d optical_from_mount(const MountPose& mount);
MountPose mount_from_optical(const Eigen::Isometry3d& base_T_optical);

/// Difference of two poses: translation [m] and rotation angle [rad].
struct PoseError {
  double translation_m{0.0};
  double rotation_rad{0.0};
};
PoseError pose_error(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b);

}  // namespace safetrack::calibration
