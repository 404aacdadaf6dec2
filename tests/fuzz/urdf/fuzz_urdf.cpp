// Fuzz target of the robot model loader (drivers/robot_model): URDF text -> RobotModel through
// load_urdf_string, the function load_urdf_file (safetrackd, the Kinect drivers) hands the
// file's text to. Relative mesh names resolve against the repository's config/robot/ folder, so
// the shipped URDF's STL mesh is loaded through assimp as in safetrackd; what is covered of the
// mesh path is name resolution, the file checks and the conversion of that one mesh (assimp's
// own parsers are not fuzzed here: mesh bytes are not part of the input).
//
// Properties of an accepted model: names index back to themselves, joints connect existing
// links, every shape size and origin is finite and not negative, forward kinematics at the zero
// pose gives finite link poses.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "fuzz_check.hpp"
#include "safetrack/robot_model/urdf_loader.hpp"

namespace {

namespace robot = safetrack::robot;

bool finite_size(const robot::Geometry& g) {
  struct Visitor {
    bool operator()(const robot::BoxShape& b) const {
      return b.size.allFinite() && (b.size.array() >= 0.0).all();
    }
    bool operator()(const robot::CylinderShape& c) const {
      return std::isfinite(c.radius) && std::isfinite(c.length) && c.radius >= 0.0 &&
             c.length >= 0.0;
    }
    bool operator()(const robot::SphereShape& s) const {
      return std::isfinite(s.radius) && s.radius >= 0.0;
    }
    bool operator()(const robot::MeshShape& m) const {
      return m.aabb_min.allFinite() && m.aabb_max.allFinite();
    }
  };
  return std::visit(Visitor{}, g);
}

void check_model(const robot::RobotModel& m) {
  for (std::size_t l = 0; l < m.link_count(); ++l) {
    const robot::Link& link = m.links()[l];
    SAFETRACK_FUZZ_CHECK(m.link_index(link.name) == static_cast<int>(l));
    for (const robot::CollisionShape& s : link.collisions) {
      SAFETRACK_FUZZ_CHECK(s.origin.matrix().allFinite());
      SAFETRACK_FUZZ_CHECK(finite_size(s.geometry));
    }
  }
  for (std::size_t j = 0; j < m.joint_count(); ++j) {
    const robot::Joint& joint = m.joints()[j];
    SAFETRACK_FUZZ_CHECK(m.joint_index(joint.name) == static_cast<int>(j));
    SAFETRACK_FUZZ_CHECK(m.joint_parent(j) < m.link_count());
    SAFETRACK_FUZZ_CHECK(m.joint_child(j) < m.link_count());
    SAFETRACK_FUZZ_CHECK(joint.origin.matrix().allFinite());
  }
  SAFETRACK_FUZZ_CHECK(m.root_link() < m.link_count());
  const std::vector<double> zero = m.zero_positions();
  std::vector<Eigen::Isometry3d> poses(m.link_count());
  SAFETRACK_FUZZ_CHECK(m.forward_kinematics(zero, poses));
  for (const Eigen::Isometry3d& p : poses) SAFETRACK_FUZZ_CHECK(p.matrix().allFinite());
  (void)m.links_moved_by_joints();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view xml(reinterpret_cast<const char*>(data), size);
  robot::UrdfLoadOptions options;
  options.package_dirs["safetrack"] = SAFETRACK_FUZZ_ROBOT_DIR;
  const auto model = robot::load_urdf_string(xml, SAFETRACK_FUZZ_ROBOT_DIR, options);
  if (!model) {
    SAFETRACK_FUZZ_CHECK(!model.error().empty());
    return 0;
  }
  check_model(*model);
  return 0;
}
