#pragma once
// The demo robot (config/robot/demo_manipulator.urdf) seen by its rear-left depth camera, panned
// to look forward-left, with the arm reaching out to the left into the view, a person-sized
// cylinder and a box on the floor. Shared by tests/depth and bench/depth.
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "safetrack/core/robot_model.hpp"
#include "safetrack/depth/depth_sim.hpp"
#include "safetrack/robot_model/urdf_loader.hpp"

namespace safetrack::depth::demo {

struct DemoScene {
  robot::RobotModel model;
  std::vector<double> q{};
  std::vector<Eigen::Isometry3d> link_poses{};
  Eigen::Isometry3d base_T_camera{Eigen::Isometry3d::Identity()};
  CameraIntrinsics intrinsics{};
  std::vector<SimObstacle> obstacles{};
  std::vector<std::uint16_t> depth{};
  std::vector<TruthLabel> truth{};
};

/// Joint configuration of the scene: arm reaching out to the left, camera panned forward-left.
inline std::vector<robot::NamedJointPosition> demo_joint_positions() {
  return {{"arm_joint1", 1.75},
          {"arm_joint2", 1.1},
          {"arm_joint3", 1.0},
          {"arm_joint4", 0.8},
          {"arm_joint5", 0.4},
          {"arm_joint6", 0.7},
          {"gripper_finger_joint", 0.02},
          {"camera_rear_left_pan_joint", -1.5708},
          {"camera_rear_left_tilt_joint", 0.25}};
}

inline robot::RobotModel load_demo_model() {
  auto model = robot::load_urdf_file(SAFETRACK_DEMO_URDF);
  if (!model) throw std::runtime_error(model.error());
  return std::move(*model);
}

/// Renders the scene (noise_sigma_1m: Kinect-like depth noise at 1 m; 0 = exact).
inline DemoScene make_demo_scene(double noise_sigma_1m = 0.0015, std::uint32_t seed = 7) {
  DemoScene s{load_demo_model()};
  s.q = s.model.zero_positions();
  const auto named = demo_joint_positions();
  if (auto st = s.model.set_positions(named, s.q); !st) throw std::runtime_error(st.error());
  s.link_poses.resize(s.model.link_count());
  s.model.forward_kinematics(s.q, s.link_poses);
  s.base_T_camera =
      s.link_poses[static_cast<std::size_t>(s.model.link_index("camera_rear_left_optical_frame"))];
  SimObstacle person;
  person.kind = SimObstacle::Kind::kCylinder;
  person.pose = Eigen::Translation3d(1.4, 2.3, 0.85) * Eigen::Isometry3d::Identity();
  person.size = Eigen::Vector3d(0.45, 0.45, 1.7);
  SimObstacle box;
  box.kind = SimObstacle::Kind::kBox;
  box.pose =
      Eigen::Translation3d(0.1, 1.6, 0.25) * Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ());
  box.size = Eigen::Vector3d(0.4, 0.4, 0.5);
  s.obstacles = {person, box};
  const auto n = static_cast<std::size_t>(s.intrinsics.width * s.intrinsics.height);
  s.depth.assign(n, 0);
  s.truth.assign(n, TruthLabel::kNoReturn);
  DepthSimOptions opt;
  opt.noise_sigma_1m = noise_sigma_1m;
  opt.seed = seed;
  render_depth(s.model, s.link_poses, s.base_T_camera, s.intrinsics, s.obstacles, opt, s.depth,
               s.truth);
  return s;
}

}  // namespace safetrack::depth::demo
