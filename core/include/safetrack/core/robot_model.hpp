#pragma once
// Kinematic model of the robot: a tree of links joined by joints (revolute, continuous,
// prismatic, fixed), each link with its collision geometry, and forward kinematics.
//
// Frames follow URDF: a joint's origin is the pose of the joint frame in its parent link's frame;
// the child link frame is the joint frame moved by the joint position along/about the joint axis.
// Link poses are expressed in the root link's frame (the robot base frame, x forward, y left,
// z up).
//
// Pure: Eigen only. A RobotModel is built once (RobotModel::create validates the tree; the URDF
// loader lives in drivers/robot_model). forward_kinematics() by joint index never allocates.
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

#include <Eigen/Geometry>

#include "safetrack/core/expected.hpp"

namespace safetrack::robot {

enum class JointType : std::uint8_t { kFixed, kRevolute, kContinuous, kPrismatic };

const char* to_string(JointType type);

/// Position limits of a revolute or prismatic joint [rad or m]; continuous and fixed have none.
struct JointLimits {
  double lower{0.0};
  double upper{0.0};
  double velocity{0.0};  ///< [rad/s or m/s], 0 if not given
  double effort{0.0};    ///< [Nm or N], 0 if not given
};

/// Axis-aligned box centred on the shape frame; `size` is the full edge lengths [m].
struct BoxShape {
  Eigen::Vector3d size{Eigen::Vector3d::Zero()};
};
/// Cylinder along the shape frame's z axis, centred on its origin [m].
struct CylinderShape {
  double radius{0.0};
  double length{0.0};
};
struct SphereShape {
  double radius{0.0};
};
/// Triangle soup in the shape frame, scale already applied: triangle i is vertices[3i..3i+2].
struct MeshShape {
  std::string source;  ///< file it was loaded from (for messages)
  std::vector<Eigen::Vector3f> vertices;
  Eigen::Vector3f aabb_min{Eigen::Vector3f::Zero()};  ///< bounding box in the shape frame
  Eigen::Vector3f aabb_max{Eigen::Vector3f::Zero()};

  std::size_t triangle_count() const { return vertices.size() / 3; }
  /// Recomputes aabb_min/aabb_max from the vertices.
  void update_bounds();
};

using Geometry = std::variant<BoxShape, CylinderShape, SphereShape, MeshShape>;

/// One collision element of a link.
struct CollisionShape {
  Eigen::Isometry3d origin{Eigen::Isometry3d::Identity()};  ///< shape frame in the link frame
  Geometry geometry{SphereShape{}};
};

struct Link {
  std::string name;
  std::vector<CollisionShape> collisions;
};

struct Joint {
  std::string name;
  JointType type{JointType::kFixed};
  std::string parent_link;
  std::string child_link;
  Eigen::Isometry3d origin{Eigen::Isometry3d::Identity()};  ///< joint frame in the parent frame
  Eigen::Vector3d axis{Eigen::Vector3d::UnitX()};           ///< unit axis in the joint frame
  JointLimits limits{};
};

/// Velocity of a link frame in the root frame: angular velocity and the linear velocity of the
/// link frame's origin [rad/s, m/s].
struct LinkVelocity {
  Eigen::Vector3d angular{Eigen::Vector3d::Zero()};
  Eigen::Vector3d linear{Eigen::Vector3d::Zero()};
};

/// A joint position given by name (e.g. from a joint-state message).
struct NamedJointPosition {
  std::string_view name;
  double position{0.0};
};

/// Rotation of URDF rpy (fixed axes X, then Y, then Z: R = Rz(yaw) Ry(pitch) Rx(roll)).
Eigen::Matrix3d rotation_from_rpy(double roll, double pitch, double yaw);

/// Bounding box of a geometry in its own shape frame (min, max corners) [m].
std::pair<Eigen::Vector3d, Eigen::Vector3d> shape_bounds(const Geometry& geometry);

class RobotModel {
 public:
  /// Validates and indexes a tree: unique non-empty names, joints referring to existing links,
  /// exactly one root, every other link the child of exactly one joint, no cycles, finite
  /// non-zero axes (normalised here), lower <= upper for revolute/prismatic, positive sizes.
  static Expected<RobotModel, std::string> create(std::string name, std::vector<Link> links,
                                                  std::vector<Joint> joints);

  const std::string& name() const { return name_; }
  std::span<const Link> links() const { return links_; }
  std::span<const Joint> joints() const { return joints_; }
  std::size_t link_count() const { return links_.size(); }
  std::size_t joint_count() const { return joints_.size(); }
  /// Index of the root link (the base frame).
  std::size_t root_link() const { return root_link_; }
  /// -1 if there is no such link/joint.
  int link_index(std::string_view name) const;
  int joint_index(std::string_view name) const;
  /// Parent and child link of joint j, by index.
  std::size_t joint_parent(std::size_t j) const { return joint_parent_[j]; }
  std::size_t joint_child(std::size_t j) const { return joint_child_[j]; }
  /// Number of joints that move (revolute, continuous, prismatic).
  std::size_t movable_joint_count() const;
  /// By link index: true if a movable joint lies between the link and the root (the arm and
  /// the pan/tilt mounts, not the base and what is fixed to it).
  std::vector<bool> links_moved_by_joints() const;

  /// Joint positions by joint index, every joint 0 (fixed joints ignore their entry).
  std::vector<double> zero_positions() const { return std::vector<double>(joints_.size(), 0.0); }

  /// Joint positions by joint index from named positions. Unknown names, fixed joints, non-finite
  /// values and revolute/prismatic positions outside their limits (by more than 1e-9) are errors;
  /// joints not named keep the value already in `positions` (resize it to joint_count() first, or
  /// start from zero_positions()).
  Status<std::string> set_positions(std::span<const NamedJointPosition> named,
                                    std::span<double> positions) const;

  /// Poses of every link in the root frame, by link index. `positions` by joint index
  /// (joint_count() entries), `link_poses` link_count() entries. Positions are used as given (no
  /// limit check: set_positions() checks). Never allocates.
  /// @return false if a span has the wrong size (nothing written then).
  bool forward_kinematics(std::span<const double> positions,
                          std::span<Eigen::Isometry3d> link_poses) const;

  /// Link poses (as forward_kinematics) and each link's velocity relative to the root, from the
  /// joint velocities `velocities` by joint index [rad/s or m/s] (joint_count() entries). Never
  /// allocates. @return false if a span has the wrong size (nothing written then).
  bool forward_velocities(std::span<const double> positions, std::span<const double> velocities,
                          std::span<Eigen::Isometry3d> link_poses,
                          std::span<LinkVelocity> link_velocities) const;

  /// Convenience for tests and tools: named positions (others 0) -> link poses by link index.
  Expected<std::vector<Eigen::Isometry3d>, std::string> forward_kinematics(
      std::span<const NamedJointPosition> named) const;

 private:
  RobotModel() = default;

  std::string name_;
  std::vector<Link> links_;
  std::vector<Joint> joints_;
  std::vector<std::size_t> joint_parent_;  ///< link index, by joint index
  std::vector<std::size_t> joint_child_;
  std::vector<std::size_t> joint_order_;  ///< joints in an order where parents come first
  std::size_t root_link_{0};
};

}  // namespace safetrack::robot
