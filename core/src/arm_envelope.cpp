#include "safetrack/core/arm_envelope.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace safetrack {

ArmEnvelope::ArmEnvelope(const robot::RobotModel& model, const ArmEnvelopeParams& params)
    : model_(&model),
      padding_m_(params.padding_m),
      link_poses_(model.link_count()),
      link_velocities_(model.link_count()) {
  if (!params.enabled) return;
  const std::vector<bool> moves = model.links_moved_by_joints();
  for (std::size_t l = 0; l < model.link_count(); ++l) {
    if (!moves[l]) continue;
    for (const robot::CollisionShape& c : model.links()[l].collisions) {
      const auto [lo, hi] = robot::shape_bounds(c.geometry);
      shapes_.push_back({l, c.origin, lo, hi, 0.5 * (hi - lo).norm()});
    }
  }
}

bool ArmEnvelope::compute(std::span<const double> positions, std::span<RobotDisc> out) {
  if (out.size() != shapes_.size() || positions.size() != model_->joint_count()) return false;
  if (!model_->forward_kinematics(positions, link_poses_)) return false;
  for (std::size_t i = 0; i < shapes_.size(); ++i) {
    const Shape& s = shapes_[i];
    const Eigen::Isometry3d pose = link_poses_[s.link] * s.origin;
    // The box's corners seen from above: centre and farthest corner give the disc.
    const Eigen::Vector3d centre = pose * (0.5 * (s.min + s.max));
    double radius = 0.0;
    for (int corner = 0; corner < 8; ++corner) {
      const Eigen::Vector3d p((corner & 1) ? s.max.x() : s.min.x(),
                              (corner & 2) ? s.max.y() : s.min.y(),
                              (corner & 4) ? s.max.z() : s.min.z());
      radius = std::max(radius, ((pose * p).head<2>() - centre.head<2>()).norm());
    }
    out[i] = {centre.head<2>(), radius + padding_m_};
  }
  return true;
}

}  // namespace safetrack

namespace safetrack {

double ArmEnvelope::point_speed_bound(std::span<const double> positions,
                                      std::span<const double> velocities) {
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  const auto finite = [](double v) { return std::isfinite(v); };
  if (!std::all_of(positions.begin(), positions.end(), finite) ||
      !std::all_of(velocities.begin(), velocities.end(), finite) ||
      !model_->forward_velocities(positions, velocities, link_poses_, link_velocities_)) {
    return kNaN;
  }
  double fastest = 0.0;
  for (const Shape& s : shapes_) {
    const Eigen::Isometry3d& link = link_poses_[s.link];
    const robot::LinkVelocity& v = link_velocities_[s.link];
    const Eigen::Vector3d centre = link * (s.origin * (0.5 * (s.min + s.max)));
    const Eigen::Vector3d at_centre = v.linear + v.angular.cross(centre - link.translation());
    // Any other point of the (padded) shape adds at most w x (its offset from the centre).
    const double reach = s.half_diagonal_m + padding_m_;
    fastest = std::max(fastest, at_centre.head<2>().norm() + v.angular.norm() * reach);
  }
  return fastest;
}

}  // namespace safetrack
