#include "safetrack/depth/primitives.hpp"

#include <algorithm>
#include <cmath>

namespace safetrack::depth {

std::vector<Primitive> make_primitives(const robot::RobotModel& model,
                                       std::span<const std::size_t> links) {
  std::vector<std::size_t> chosen(links.begin(), links.end());
  if (chosen.empty()) {
    for (std::size_t i = 0; i < model.link_count(); ++i) chosen.push_back(i);
  }
  std::vector<Primitive> out;
  for (std::size_t li : chosen) {
    for (const auto& col : model.links()[li].collisions) {
      Primitive p;
      p.link = li;
      p.link_T_shape = col.origin;
      if (const auto* b = std::get_if<robot::BoxShape>(&col.geometry)) {
        p.kind = Primitive::Kind::kBox;
        p.half = 0.5 * b->size;
      } else if (const auto* c = std::get_if<robot::CylinderShape>(&col.geometry)) {
        p.kind = Primitive::Kind::kCylinder;
        p.half = Eigen::Vector3d(c->radius, c->radius, 0.5 * c->length);
      } else if (const auto* s = std::get_if<robot::SphereShape>(&col.geometry)) {
        p.kind = Primitive::Kind::kSphere;
        p.half = Eigen::Vector3d::Constant(s->radius);
      } else {
        const auto [lo, hi] = robot::shape_bounds(col.geometry);
        p.kind = Primitive::Kind::kBox;
        p.half = (0.5 * (hi - lo)).cwiseMax(1e-4);
        p.link_T_shape = col.origin * Eigen::Translation3d(0.5 * (hi + lo));
      }
      out.push_back(p);
    }
  }
  return out;
}

double distance_to_primitive(const Primitive& shape, const Eigen::Vector3d& p) {
  switch (shape.kind) {
    case Primitive::Kind::kBox:
      return (p.cwiseAbs() - shape.half).cwiseMax(0.0).norm();
    case Primitive::Kind::kCylinder: {
      const double radial = std::max(std::hypot(p.x(), p.y()) - shape.half.x(), 0.0);
      const double axial = std::max(std::abs(p.z()) - shape.half.z(), 0.0);
      return std::hypot(radial, axial);
    }
    case Primitive::Kind::kSphere:
      return std::max(p.norm() - shape.half.x(), 0.0);
  }
  return 0.0;
}

}  // namespace safetrack::depth
