// RobotModel (core): tree validation, joint positions by name, forward kinematics against poses
// worked out by hand.
#include "safetrack/core/robot_model.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace safetrack::robot {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kTol = 1e-12;

Joint make_joint(std::string name, JointType type, std::string parent, std::string child,
                 Eigen::Vector3d xyz, Eigen::Vector3d axis = Eigen::Vector3d::UnitZ(),
                 JointLimits limits = {-kPi, kPi}) {
  Joint j;
  j.name = std::move(name);
  j.type = type;
  j.parent_link = std::move(parent);
  j.child_link = std::move(child);
  j.origin = Eigen::Translation3d(xyz) * Eigen::Isometry3d::Identity();
  j.axis = std::move(axis);
  j.limits = limits;
  return j;
}

/// base --j1 (revolute z, at (0,0,0.5))--> l1 --j2 (revolute y, at (0.3,0,0))--> l2
///      --j3 (prismatic x, at (0.2,0,0), limits 0..0.5)--> l3 --tool (fixed, rpy 0 0 pi/2,
///      at (0.1,0,0))--> tool
RobotModel three_joint_chain() {
  std::vector<Link> links{{"base", {}}, {"l1", {}}, {"l2", {}}, {"l3", {}}, {"tool", {}}};
  std::vector<Joint> joints{
      make_joint("j1", JointType::kRevolute, "base", "l1", {0, 0, 0.5}),
      make_joint("j2", JointType::kRevolute, "l1", "l2", {0.3, 0, 0}, Eigen::Vector3d::UnitY()),
      make_joint("j3", JointType::kPrismatic, "l2", "l3", {0.2, 0, 0}, Eigen::Vector3d::UnitX(),
                 {0.0, 0.5}),
      make_joint("tool_joint", JointType::kFixed, "l3", "tool", {0.1, 0, 0})};
  joints[3].origin.linear() = rotation_from_rpy(0, 0, kPi / 2);
  auto model = RobotModel::create("chain", std::move(links), std::move(joints));
  EXPECT_TRUE(model.has_value()) << (model ? "" : model.error());
  return std::move(*model);
}

void expect_pose(const Eigen::Isometry3d& actual, const Eigen::Vector3d& position,
                 const Eigen::Matrix3d& rotation) {
  EXPECT_TRUE(actual.translation().isApprox(position, 1e-12) ||
              (actual.translation() - position).norm() < kTol)
      << "position " << actual.translation().transpose() << " expected " << position.transpose();
  EXPECT_LT((actual.linear() - rotation).norm(), 1e-12) << "rotation\n"
                                                        << actual.linear() << "\nexpected\n"
                                                        << rotation;
}

TEST(RobotModelTest, ForwardKinematicsAtZeroIsTheSumOfOffsets) {
  const RobotModel m = three_joint_chain();
  const auto poses = m.forward_kinematics(std::span<const NamedJointPosition>{});
  ASSERT_TRUE(poses.has_value());
  const auto& p = *poses;
  // All joints at 0: frames only translate. l1 (0,0,0.5), l2 (0.3,0,0.5), l3 (0.5,0,0.5); tool
  // at (0.6,0,0.5) rotated by yaw 90 deg.
  expect_pose(p[static_cast<std::size_t>(m.link_index("l1"))], {0, 0, 0.5},
              Eigen::Matrix3d::Identity());
  expect_pose(p[static_cast<std::size_t>(m.link_index("l2"))], {0.3, 0, 0.5},
              Eigen::Matrix3d::Identity());
  expect_pose(p[static_cast<std::size_t>(m.link_index("l3"))], {0.5, 0, 0.5},
              Eigen::Matrix3d::Identity());
  Eigen::Matrix3d yaw90;
  yaw90 << 0, -1, 0, 1, 0, 0, 0, 0, 1;
  expect_pose(p[static_cast<std::size_t>(m.link_index("tool"))], {0.6, 0, 0.5}, yaw90);
}

TEST(RobotModelTest, ForwardKinematicsMatchesHandComputedPose) {
  const RobotModel m = three_joint_chain();
  const std::vector<NamedJointPosition> q{{"j1", kPi / 2}, {"j2", kPi / 2}, {"j3", 0.1}};
  const auto poses = m.forward_kinematics(q);
  ASSERT_TRUE(poses.has_value()) << poses.error();
  const auto& p = *poses;
  // l1 = Trans(0,0,0.5) Rz(90):       R1 = [0 -1 0; 1 0 0; 0 0 1], origin (0,0,0.5).
  // l2 = l1 Trans(0.3,0,0) Ry(90):    origin (0,0,0.5) + R1 (0.3,0,0) = (0,0.3,0.5);
  //      Ry(90) = [0 0 1; 0 1 0; -1 0 0], R2 = R1 Ry(90) = [0 -1 0; 0 0 1; -1 0 0].
  // l3 = l2 Trans(0.2,0,0) Trans(0.1 x): origin (0,0.3,0.5) + R2 (0.3,0,0) = (0,0.3,0.2);
  //      R3 = R2 (link x axis points down: R2 (1,0,0) = (0,0,-1)).
  // tool = l3 Trans(0.1,0,0) Rz(90):  origin (0,0.3,0.2) + R2 (0.1,0,0) = (0,0.3,0.1);
  //      Rtool = R2 Rz(90) = [0 -1 0; 0 0 1; -1 0 0][0 -1 0; 1 0 0; 0 0 1] = [-1 0 0; 0 0 1; 0 1
  //      0].
  Eigen::Matrix3d r1;
  r1 << 0, -1, 0, 1, 0, 0, 0, 0, 1;
  Eigen::Matrix3d r2;
  r2 << 0, -1, 0, 0, 0, 1, -1, 0, 0;
  Eigen::Matrix3d rt;
  rt << -1, 0, 0, 0, 0, 1, 0, 1, 0;
  expect_pose(p[static_cast<std::size_t>(m.link_index("base"))], {0, 0, 0},
              Eigen::Matrix3d::Identity());
  expect_pose(p[static_cast<std::size_t>(m.link_index("l1"))], {0, 0, 0.5}, r1);
  expect_pose(p[static_cast<std::size_t>(m.link_index("l2"))], {0, 0.3, 0.5}, r2);
  expect_pose(p[static_cast<std::size_t>(m.link_index("l3"))], {0, 0.3, 0.2}, r2);
  expect_pose(p[static_cast<std::size_t>(m.link_index("tool"))], {0, 0.3, 0.1}, rt);
}

TEST(RobotModelTest, ForwardKinematicsByIndexChecksSpanSizes) {
  const RobotModel m = three_joint_chain();
  std::vector<double> q = m.zero_positions();
  std::vector<Eigen::Isometry3d> poses(m.link_count());
  EXPECT_TRUE(m.forward_kinematics(q, poses));
  std::vector<Eigen::Isometry3d> short_poses(m.link_count() - 1);
  EXPECT_FALSE(m.forward_kinematics(q, short_poses));
  q.pop_back();
  EXPECT_FALSE(m.forward_kinematics(q, poses));
}

// Link velocities from the joint velocities match the motion of the link frames between two
// nearby joint positions (a central difference of forward kinematics), for revolute and
// prismatic joints and the fixed tool frame they carry.
TEST(RobotModelTest, ForwardVelocitiesMatchTheDifferenceOfPoses) {
  const RobotModel m = three_joint_chain();
  const std::vector<double> q{0.4, -0.7, 0.2, 0.0};
  const std::vector<double> qdot{1.3, -0.8, 0.5, 0.0};
  std::vector<Eigen::Isometry3d> poses(m.link_count());
  std::vector<LinkVelocity> velocities(m.link_count());
  ASSERT_TRUE(m.forward_velocities(q, qdot, poses, velocities));
  constexpr double h = 1e-6;
  std::vector<double> q_plus(q.size());
  std::vector<double> q_minus(q.size());
  for (std::size_t j = 0; j < q.size(); ++j) {
    q_plus[j] = q[j] + h * qdot[j];
    q_minus[j] = q[j] - h * qdot[j];
  }
  std::vector<Eigen::Isometry3d> plus(m.link_count());
  std::vector<Eigen::Isometry3d> minus(m.link_count());
  ASSERT_TRUE(m.forward_kinematics(q_plus, plus));
  ASSERT_TRUE(m.forward_kinematics(q_minus, minus));
  for (std::size_t l = 0; l < m.link_count(); ++l) {
    const Eigen::Vector3d linear = (plus[l].translation() - minus[l].translation()) / (2 * h);
    // d/dt R = [w]x R: the skew part of (R+ - R-) R^T / 2h.
    const Eigen::Matrix3d w =
        (plus[l].linear() - minus[l].linear()) / (2 * h) * poses[l].linear().transpose();
    const Eigen::Vector3d angular(w(2, 1), w(0, 2), w(1, 0));
    EXPECT_LT((velocities[l].linear - linear).norm(), 1e-6) << m.links()[l].name;
    EXPECT_LT((velocities[l].angular - angular).norm(), 1e-6) << m.links()[l].name;
  }
  std::vector<double> short_qdot(qdot.begin(), qdot.end() - 1);
  EXPECT_FALSE(m.forward_velocities(q, short_qdot, poses, velocities));
}

TEST(RobotModelTest, RpyIsFixedAxisXYZ) {
  // rpy (pi/2, 0, pi/2): Rz(90) Rx(90). Rx(90) maps y to z; then Rz(90) leaves z: y -> z.
  // x -> (Rx) x -> (Rz) y.
  const Eigen::Matrix3d r = rotation_from_rpy(kPi / 2, 0, kPi / 2);
  EXPECT_LT((r * Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitY()).norm(), kTol);
  EXPECT_LT((r * Eigen::Vector3d::UnitY() - Eigen::Vector3d::UnitZ()).norm(), kTol);
}

TEST(RobotModelTest, UnknownJointNameIsAnError) {
  const RobotModel m = three_joint_chain();
  const std::vector<NamedJointPosition> q{{"j1", 0.1}, {"elbow", 0.2}};
  const auto poses = m.forward_kinematics(q);
  ASSERT_FALSE(poses.has_value());
  EXPECT_NE(poses.error().find("unknown joint 'elbow'"), std::string::npos) << poses.error();
}

TEST(RobotModelTest, PositionChecks) {
  const RobotModel m = three_joint_chain();
  std::vector<double> q = m.zero_positions();
  const std::vector<NamedJointPosition> beyond{{"j3", 0.6}};  // limits 0..0.5
  const auto st = m.set_positions(beyond, q);
  ASSERT_FALSE(st.has_value());
  EXPECT_NE(st.error().find("outside limits"), std::string::npos) << st.error();
  const std::vector<NamedJointPosition> fixed{{"tool_joint", 0.0}};
  EXPECT_FALSE(m.set_positions(fixed, q).has_value());
  const std::vector<NamedJointPosition> nan{{"j1", std::nan("")}};
  EXPECT_FALSE(m.set_positions(nan, q).has_value());
  const std::vector<NamedJointPosition> ok{{"j3", 0.5}, {"j1", -1.0}};
  ASSERT_TRUE(m.set_positions(ok, q).has_value());
  EXPECT_EQ(q[static_cast<std::size_t>(m.joint_index("j3"))], 0.5);
  EXPECT_EQ(q[static_cast<std::size_t>(m.joint_index("j1"))], -1.0);
}

TEST(RobotModelTest, ContinuousJointHasNoLimits) {
  std::vector<Link> links{{"a", {}}, {"b", {}}};
  std::vector<Joint> joints{make_joint("wheel", JointType::kContinuous, "a", "b", {0, 0, 0},
                                       Eigen::Vector3d(0, 0, 2.0), {0.0, 0.0})};
  auto m = RobotModel::create("wheel", std::move(links), std::move(joints));
  ASSERT_TRUE(m.has_value()) << m.error();
  EXPECT_NEAR(m->joints()[0].axis.norm(), 1.0, kTol);  // normalised
  const std::vector<NamedJointPosition> q{{"wheel", 7.0}};
  const auto p = m->forward_kinematics(q);
  ASSERT_TRUE(p.has_value()) << p.error();
  // Rotation of 7 rad about z: x axis -> (cos 7, sin 7, 0).
  const Eigen::Vector3d x = (*p)[1].linear() * Eigen::Vector3d::UnitX();
  EXPECT_NEAR(x.x(), std::cos(7.0), kTol);
  EXPECT_NEAR(x.y(), std::sin(7.0), kTol);
}

TEST(RobotModelTest, InvalidTreesAreRejected) {
  auto make = [](std::vector<Joint> joints) {
    std::vector<Link> links{{"a", {}}, {"b", {}}, {"c", {}}};
    return RobotModel::create("bad", std::move(links), std::move(joints));
  };
  const auto rev = JointType::kRevolute;
  struct Case {
    std::vector<Joint> joints;
    std::string message;
  };
  std::vector<Case> cases;
  cases.push_back({{make_joint("j", rev, "a", "b", {0, 0, 0})}, "exactly one root"});
  cases.push_back(
      {{make_joint("j", rev, "a", "b", {0, 0, 0}), make_joint("k", rev, "x", "c", {0, 0, 0})},
       "unknown parent link 'x'"});
  cases.push_back(
      {{make_joint("j", rev, "a", "b", {0, 0, 0}), make_joint("j", rev, "a", "c", {0, 0, 0})},
       "duplicate joint name"});
  cases.push_back(
      {{make_joint("j", rev, "a", "b", {0, 0, 0}), make_joint("k", rev, "a", "b", {0, 0, 0})},
       "already has parent joint"});
  cases.push_back({{make_joint("j", rev, "a", "b", {0, 0, 0}, Eigen::Vector3d::Zero()),
                    make_joint("k", rev, "a", "c", {0, 0, 0})},
                   "axis"});
  cases.push_back({{make_joint("j", rev, "a", "b", {0, 0, 0}, Eigen::Vector3d::UnitZ(), {1, -1}),
                    make_joint("k", rev, "a", "c", {0, 0, 0})},
                   "limits"});
  for (const auto& c : cases) {
    const auto m = make(c.joints);
    ASSERT_FALSE(m.has_value()) << c.message;
    EXPECT_NE(m.error().find(c.message), std::string::npos) << m.error();
  }
  // A cycle: b -> c -> b, with a alone as root... a is root, b and c are each other's parents.
  std::vector<Link> links{{"a", {}}, {"b", {}}, {"c", {}}};
  std::vector<Joint> cyc{make_joint("j", rev, "b", "c", {0, 0, 0}),
                         make_joint("k", rev, "c", "b", {0, 0, 0})};
  const auto m = RobotModel::create("cycle", std::move(links), std::move(cyc));
  ASSERT_FALSE(m.has_value());
  EXPECT_NE(m.error().find("cycle"), std::string::npos) << m.error();
}

TEST(RobotModelTest, InvalidGeometryIsRejected) {
  Link l{"a", {}};
  l.collisions.resize(1);
  l.collisions[0].geometry.emplace<CylinderShape>(CylinderShape{0.1, -1.0});
  std::vector<Link> links;
  links.push_back(std::move(l));
  const auto m = RobotModel::create(std::string("g"), std::move(links), std::vector<Joint>{});
  ASSERT_FALSE(m.has_value());
  EXPECT_NE(m.error().find("cylinder"), std::string::npos) << m.error();
}

}  // namespace
}  // namespace safetrack::robot
