#include "safetrack/core/robot_model.hpp"

#include <algorithm>
#include <cmath>
#include <unordered_map>

namespace safetrack::robot {

const char* to_string(JointType type) {
  switch (type) {
    case JointType::kFixed:
      return "fixed";
    case JointType::kRevolute:
      return "revolute";
    case JointType::kContinuous:
      return "continuous";
    case JointType::kPrismatic:
      return "prismatic";
  }
  return "?";
}

void MeshShape::update_bounds() {
  if (vertices.empty()) {
    aabb_min.setZero();
    aabb_max.setZero();
    return;
  }
  aabb_min = vertices.front();
  aabb_max = vertices.front();
  for (const auto& v : vertices) {
    aabb_min = aabb_min.cwiseMin(v);
    aabb_max = aabb_max.cwiseMax(v);
  }
}

Eigen::Matrix3d rotation_from_rpy(double roll, double pitch, double yaw) {
  return (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

std::pair<Eigen::Vector3d, Eigen::Vector3d> shape_bounds(const Geometry& geometry) {
  struct Visitor {
    std::pair<Eigen::Vector3d, Eigen::Vector3d> operator()(const BoxShape& b) const {
      return {-0.5 * b.size, 0.5 * b.size};
    }
    std::pair<Eigen::Vector3d, Eigen::Vector3d> operator()(const CylinderShape& c) const {
      const Eigen::Vector3d h(c.radius, c.radius, 0.5 * c.length);
      return {-h, h};
    }
    std::pair<Eigen::Vector3d, Eigen::Vector3d> operator()(const SphereShape& s) const {
      return {Eigen::Vector3d::Constant(-s.radius), Eigen::Vector3d::Constant(s.radius)};
    }
    std::pair<Eigen::Vector3d, Eigen::Vector3d> operator()(const MeshShape& m) const {
      return {m.aabb_min.cast<double>(), m.aabb_max.cast<double>()};
    }
  };
  return std::visit(Visitor{}, geometry);
}

namespace {

bool positive_finite(double v) {
  return std::isfinite(v) && v > 0.0;
}

std::string check_geometry(const Link& link, const CollisionShape& shape) {
  const std::string where = "link '" + link.name + "': ";
  if (!shape.origin.matrix().allFinite()) return where + "collision origin is not finite";
  if (const auto* b = std::get_if<BoxShape>(&shape.geometry)) {
    if (!(positive_finite(b->size.x()) && positive_finite(b->size.y()) &&
          positive_finite(b->size.z()))) {
      return where + "box size must be three positive numbers";
    }
  } else if (const auto* c = std::get_if<CylinderShape>(&shape.geometry)) {
    if (!positive_finite(c->radius) || !positive_finite(c->length)) {
      return where + "cylinder radius and length must be positive";
    }
  } else if (const auto* s = std::get_if<SphereShape>(&shape.geometry)) {
    if (!positive_finite(s->radius)) return where + "sphere radius must be positive";
  } else if (const auto* m = std::get_if<MeshShape>(&shape.geometry)) {
    if (m->vertices.empty() || m->vertices.size() % 3 != 0) {
      return where + "mesh '" + m->source + "' has no triangles";
    }
  }
  return {};
}

}  // namespace

Expected<RobotModel, std::string> RobotModel::create(std::string name, std::vector<Link> links,
                                                     std::vector<Joint> joints) {
  using U = Unexpected<std::string>;
  if (links.empty()) return U{"robot '" + name + "' has no links"};
  std::unordered_map<std::string, std::size_t> link_of;
  for (std::size_t i = 0; i < links.size(); ++i) {
    if (links[i].name.empty()) return U{"a link has an empty name"};
    if (!link_of.emplace(links[i].name, i).second) {
      return U{"duplicate link name '" + links[i].name + "'"};
    }
    for (const auto& shape : links[i].collisions) {
      if (auto err = check_geometry(links[i], shape); !err.empty()) return U{err};
    }
  }
  RobotModel model;
  model.joint_parent_.resize(joints.size());
  model.joint_child_.resize(joints.size());
  std::vector<int> parent_joint(links.size(), -1);
  std::unordered_map<std::string, std::size_t> joint_names;
  for (std::size_t j = 0; j < joints.size(); ++j) {
    Joint& joint = joints[j];
    const std::string where = "joint '" + joint.name + "': ";
    if (joint.name.empty()) return U{"a joint has an empty name"};
    if (!joint_names.emplace(joint.name, j).second) {
      return U{"duplicate joint name '" + joint.name + "'"};
    }
    const auto p = link_of.find(joint.parent_link);
    if (p == link_of.end()) return U{where + "unknown parent link '" + joint.parent_link + "'"};
    const auto c = link_of.find(joint.child_link);
    if (c == link_of.end()) return U{where + "unknown child link '" + joint.child_link + "'"};
    if (p->second == c->second) return U{where + "parent and child are the same link"};
    if (parent_joint[c->second] >= 0) {
      return U{where + "link '" + joint.child_link + "' already has parent joint '" +
               joints[static_cast<std::size_t>(parent_joint[c->second])].name + "'"};
    }
    parent_joint[c->second] = static_cast<int>(j);
    model.joint_parent_[j] = p->second;
    model.joint_child_[j] = c->second;
    if (!joint.origin.matrix().allFinite()) return U{where + "origin is not finite"};
    if (joint.type != JointType::kFixed) {
      const double n = joint.axis.norm();
      if (!std::isfinite(n) || n < 1e-9) return U{where + "axis must be a non-zero vector"};
      joint.axis /= n;
    }
    if (joint.type == JointType::kRevolute || joint.type == JointType::kPrismatic) {
      if (!std::isfinite(joint.limits.lower) || !std::isfinite(joint.limits.upper) ||
          joint.limits.lower > joint.limits.upper) {
        return U{where + "limits need finite lower <= upper"};
      }
    }
  }
  std::size_t roots = 0;
  for (std::size_t i = 0; i < links.size(); ++i) {
    if (parent_joint[i] < 0) {
      ++roots;
      model.root_link_ = i;
    }
  }
  if (roots != 1) {
    return U{"robot '" + name + "' must have exactly one root link, has " + std::to_string(roots)};
  }
  // Breadth-first from the root: every link reached once, parents before children. A link not
  // reached sits on a cycle.
  std::vector<std::vector<std::size_t>> child_joints(links.size());
  for (std::size_t j = 0; j < joints.size(); ++j) child_joints[model.joint_parent_[j]].push_back(j);
  std::vector<std::size_t> queue{model.root_link_};
  for (std::size_t head = 0; head < queue.size(); ++head) {
    for (std::size_t j : child_joints[queue[head]]) {
      model.joint_order_.push_back(j);
      queue.push_back(model.joint_child_[j]);
    }
  }
  if (queue.size() != links.size()) return U{"robot '" + name + "': the joints form a cycle"};
  model.name_ = std::move(name);
  model.links_ = std::move(links);
  model.joints_ = std::move(joints);
  return model;
}

int RobotModel::link_index(std::string_view name) const {
  for (std::size_t i = 0; i < links_.size(); ++i) {
    if (links_[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

int RobotModel::joint_index(std::string_view name) const {
  for (std::size_t i = 0; i < joints_.size(); ++i) {
    if (joints_[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

std::size_t RobotModel::movable_joint_count() const {
  return static_cast<std::size_t>(std::count_if(
      joints_.begin(), joints_.end(), [](const Joint& j) { return j.type != JointType::kFixed; }));
}

std::vector<bool> RobotModel::links_moved_by_joints() const {
  std::vector<bool> moved(links_.size(), false);
  for (const std::size_t j : joint_order_) {  // parents first
    moved[joint_child_[j]] = moved[joint_parent_[j]] || joints_[j].type != JointType::kFixed;
  }
  return moved;
}

Status<std::string> RobotModel::set_positions(std::span<const NamedJointPosition> named,
                                              std::span<double> positions) const {
  using U = Unexpected<std::string>;
  if (positions.size() != joints_.size()) {
    return U{"positions has " + std::to_string(positions.size()) + " entries, robot has " +
             std::to_string(joints_.size()) + " joints"};
  }
  for (const auto& np : named) {
    const int j = joint_index(np.name);
    if (j < 0) return U{"unknown joint '" + std::string(np.name) + "'"};
    const Joint& joint = joints_[static_cast<std::size_t>(j)];
    if (joint.type == JointType::kFixed) {
      return U{"joint '" + joint.name + "' is fixed and has no position"};
    }
    if (!std::isfinite(np.position)) return U{"joint '" + joint.name + "': position not finite"};
    if (joint.type != JointType::kContinuous &&
        (np.position < joint.limits.lower - 1e-9 || np.position > joint.limits.upper + 1e-9)) {
      return U{"joint '" + joint.name + "': position " + std::to_string(np.position) +
               " outside limits [" + std::to_string(joint.limits.lower) + ", " +
               std::to_string(joint.limits.upper) + "]"};
    }
    positions[static_cast<std::size_t>(j)] = np.position;
  }
  return {};
}

bool RobotModel::forward_kinematics(std::span<const double> positions,
                                    std::span<Eigen::Isometry3d> link_poses) const {
  if (positions.size() != joints_.size() || link_poses.size() != links_.size()) return false;
  link_poses[root_link_].setIdentity();
  for (std::size_t j : joint_order_) {
    const Joint& joint = joints_[j];
    Eigen::Isometry3d pose = link_poses[joint_parent_[j]] * joint.origin;
    switch (joint.type) {
      case JointType::kFixed:
        break;
      case JointType::kRevolute:
      case JointType::kContinuous:
        pose.rotate(Eigen::AngleAxisd(positions[j], joint.axis));
        break;
      case JointType::kPrismatic:
        pose.translate(positions[j] * joint.axis);
        break;
    }
    link_poses[joint_child_[j]] = pose;
  }
  return true;
}

bool RobotModel::forward_velocities(std::span<const double> positions,
                                    std::span<const double> velocities,
                                    std::span<Eigen::Isometry3d> link_poses,
                                    std::span<LinkVelocity> link_velocities) const {
  if (velocities.size() != joints_.size() || link_velocities.size() != links_.size() ||
      !forward_kinematics(positions, link_poses)) {
    return false;
  }
  link_velocities[root_link_] = LinkVelocity{};
  for (std::size_t j : joint_order_) {  // parents first
    const Joint& joint = joints_[j];
    const std::size_t parent = joint_parent_[j];
    const std::size_t child = joint_child_[j];
    const LinkVelocity& vp = link_velocities[parent];
    // The child origin rides on the parent's motion; the joint adds its own along its axis,
    // which its own rotation leaves unchanged (so the joint frame's axis is the child's too).
    const Eigen::Vector3d axis = (link_poses[parent] * joint.origin).linear() * joint.axis;
    LinkVelocity vc;
    vc.angular = vp.angular;
    vc.linear = vp.linear + vp.angular.cross(link_poses[child].translation() -
                                             link_poses[parent].translation());
    if (joint.type == JointType::kRevolute || joint.type == JointType::kContinuous) {
      vc.angular += velocities[j] * axis;
    } else if (joint.type == JointType::kPrismatic) {
      vc.linear += velocities[j] * axis;
    }
    link_velocities[child] = vc;
  }
  return true;
}

Expected<std::vector<Eigen::Isometry3d>, std::string> RobotModel::forward_kinematics(
    std::span<const NamedJointPosition> named) const {
  std::vector<double> q = zero_positions();
  if (auto st = set_positions(named, q); !st) return Unexpected{st.error()};
  std::vector<Eigen::Isometry3d> poses(links_.size(), Eigen::Isometry3d::Identity());
  forward_kinematics(q, poses);
  return poses;
}

}  // namespace safetrack::robot
