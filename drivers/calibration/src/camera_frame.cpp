#include "safetrack/calibration/camera_frame.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace safetrack::calibration {
namespace {

constexpr double kDeg = M_PI / 180.0;

Eigen::Matrix3d body_R_optical() {
  // Optical axes in the body frame: x_opt = -y, y_opt = -z, z_opt = x.
  Eigen::Matrix3d r;
  r << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  return r;
}

}  // namespace

std::size_t rigid_mount_link(const robot::RobotModel& model, std::size_t link) {
  for (;;) {
    bool found = false;
    for (std::size_t j = 0; j < model.joint_count(); ++j) {
      if (model.joint_child(j) != link) continue;
      found = true;
      if (model.joints()[j].type != robot::JointType::kFixed) return link;
      link = model.joint_parent(j);
      break;
    }
    if (!found) return link;  // the root
  }
}

CameraFrame find_camera_frame(const robot::RobotModel& model,
                              const Eigen::Isometry3d& base_T_camera_home, double max_distance_m,
                              double max_angle_rad) {
  CameraFrame frame;
  frame.mount_link = model.root_link();
  auto poses = model.forward_kinematics(std::span<const robot::NamedJointPosition>{});
  if (poses) {
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t l = 0; l < model.link_count(); ++l) {
      const PoseError e = pose_error((*poses)[l], base_T_camera_home);
      if (e.translation_m > max_distance_m || e.rotation_rad > max_angle_rad) continue;
      const double score = e.translation_m + 0.1 * e.rotation_rad;
      if (score < best) {
        best = score;
        frame.optical_link = static_cast<int>(l);
      }
    }
  }
  if (frame.optical_link >= 0) {
    const auto l = static_cast<std::size_t>(frame.optical_link);
    frame.optical_link_name = model.links()[l].name;
    frame.mount_link = rigid_mount_link(model, l);
  }
  frame.mount_link_name = model.links()[frame.mount_link].name;
  return frame;
}

Eigen::Isometry3d optical_from_mount(const MountPose& m) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.translate(Eigen::Vector3d(m.x_m, m.y_m, m.z_m));
  t.rotate(Eigen::AngleAxisd(m.yaw_deg * kDeg, Eigen::Vector3d::UnitZ()));
  t.rotate(Eigen::AngleAxisd(m.pitch_deg * kDeg, Eigen::Vector3d::UnitY()));
  t.rotate(Eigen::AngleAxisd(m.roll_deg * kDeg, Eigen::Vector3d::UnitX()));
  t.rotate(body_R_optical());
  return t;
}

MountPose mount_from_optical(const Eigen::Isometry3d& base_T_optical) {
  const Eigen::Matrix3d r = base_T_optical.linear() * body_R_optical().transpose();
  MountPose m;
  m.x_m = base_T_optical.translation().x();
  m.y_m = base_T_optical.translation().y();
  m.z_m = base_T_optical.translation().z();
  m.yaw_deg = std::atan2(r(1, 0), r(0, 0)) / kDeg;
  m.pitch_deg = std::asin(std::clamp(-r(2, 0), -1.0, 1.0)) / kDeg;
  m.roll_deg = std::atan2(r(2, 1), r(2, 2)) / kDeg;
  return m;
}

PoseError pose_error(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  const Eigen::AngleAxisd d(a.linear().transpose() * b.linear());
  return {(a.translation() - b.translation()).norm(), std::abs(d.angle())};
}

}  // namespace safetrack::calibration
