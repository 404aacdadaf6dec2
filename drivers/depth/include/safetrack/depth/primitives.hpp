#pragma once
// The robot's collision geometry reduced to the three primitives the depth preprocessing tests
// against: boxes, z-axis cylinders and spheres, each fixed to one link. A mesh is replaced by its
// bounding box in its own frame (conservative: it covers at least the mesh).
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include <Eigen/Geometry>

#include "safetrack/core/robot_model.hpp"

namespace safetrack::depth {

struct Primitive {
  enum class Kind : std::uint8_t { kBox, kCylinder, kSphere };
  std::size_t link{0};                                            ///< link index in the model
  Eigen::Isometry3d link_T_shape{Eigen::Isometry3d::Identity()};  ///< centred shape frame
  Kind kind{Kind::kSphere};
  /// Box: half edge lengths; cylinder: (radius, radius, half length); sphere: (r, r, r) [m].
  Eigen::Vector3d half{Eigen::Vector3d::Zero()};
};

/// Primitives of the collision shapes of `links` (link indices; empty span = every link).
std::vector<Primitive> make_primitives(const robot::RobotModel& model,
                                       std::span<const std::size_t> links = {});

/// Euclidean distance from a point given in the primitive's frame to the primitive (0 inside).
double distance_to_primitive(const Primitive& shape, const Eigen::Vector3d& p_shape);

}  // namespace safetrack::depth
