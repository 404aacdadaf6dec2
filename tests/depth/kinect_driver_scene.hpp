#pragma once
// A KinectDriver scene for tests: the demo robot (config/robot/demo_manipulator.urdf) seen from
// a camera 2.5 m in front of it, looking back at it, with the arm leaning forward towards the
// camera (shoulder arm_joint2 at 1 rad), so that the arm's pixels at that pose are mostly away
// from where its home pose (straight up) would put them. Frames are rendered with the driver's
// own camera pose. Shared by kinect_driver_test.cpp and kinect_fakenect_test.cpp.
#include <cmath>
#include <cstdint>
#include <span>
#include <stdexcept>
#include <vector>

#include "demo_scene.hpp"
#include "safetrack/depth/depth_sim.hpp"
#include "safetrack/drivers/joint_positions.hpp"
#include "safetrack/drivers/kinect/kinect_driver.hpp"

namespace safetrack::drivers::kinect::scene {

inline SensorMount front_mount() {
  return SensorMount{2.5, 0.0, 1.0, M_PI};
}

inline KinectParams scene_params() {
  KinectParams p;
  p.pitch_deg = 5.0;
  return p;
}

/// Joint positions by joint index: the home pose with arm_joint2 (shoulder) at `shoulder_rad`.
inline std::vector<double> leaning_arm(const robot::RobotModel& model, double shoulder_rad = 1.0) {
  std::vector<double> q = model.zero_positions();
  const robot::NamedJointPosition shoulder{"arm_joint2", shoulder_rad};
  if (auto st = model.set_positions(std::span(&shoulder, 1), q); !st) {
    throw std::runtime_error(st.error());
  }
  return q;
}

inline JointPositions to_joint_positions(std::span<const double> q, MonoTimeNs stamp_ns) {
  JointPositions jp;
  jp.stamp_ns = stamp_ns;
  jp.count = static_cast<std::uint32_t>(q.size());
  for (std::size_t j = 0; j < q.size(); ++j) jp.by_joint_index[j] = q[j];
  return jp;
}

inline void publish(JointPositionsInput& input, const JointPositions& value) {
  input.write_slot() = value;
  input.publish();
}

/// A person-sized cylinder standing on the floor at (x, y).
inline depth::SimObstacle standing_cylinder(double x, double y, double radius = 0.15) {
  depth::SimObstacle c;
  c.kind = depth::SimObstacle::Kind::kCylinder;
  c.pose = Eigen::Translation3d(x, y, 0.85) * Eigen::Isometry3d::Identity();
  c.size = Eigen::Vector3d(2 * radius, 2 * radius, 1.7);
  return c;
}

/// Depth [mm] of the robot at joint positions `q` and `obstacles`, seen by `driver`'s camera.
inline std::vector<std::uint16_t> render(const KinectDriver& driver, std::span<const double> q,
                                         std::span<const depth::SimObstacle> obstacles,
                                         double noise_sigma_1m = 0.0, std::uint32_t seed = 1) {
  const robot::RobotModel& model = driver.model();
  std::vector<Eigen::Isometry3d> poses(model.link_count());
  if (!model.forward_kinematics(q, poses)) throw std::runtime_error("forward kinematics");
  const depth::CameraIntrinsics intrinsics = scene_params().camera_intrinsics();
  const auto n = static_cast<std::size_t>(intrinsics.width * intrinsics.height);
  std::vector<std::uint16_t> depth_mm(n, 0);
  std::vector<depth::TruthLabel> truth(n);
  depth::DepthSimOptions options;
  options.noise_sigma_1m = noise_sigma_1m;
  options.seed = seed;
  depth::render_depth(model, poses, driver.base_T_camera(), intrinsics, obstacles, options,
                      depth_mm, truth);
  return depth_mm;
}

}  // namespace safetrack::drivers::kinect::scene
