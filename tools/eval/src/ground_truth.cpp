#include "safetrack/eval/ground_truth.hpp"

#include <cmath>
#include <map>

#include "safetrack/core/pose2d.hpp"

namespace safetrack::eval {

GroundTruth::GroundTruth(const sim::SimWorld& world, std::span<const LidarSpec> lidars,
                         const TruthParams& params)
    : world_(world), params_(params) {
  for (const LidarSpec& l : lidars) {
    sim::SimLidarParams p = l.params;
    p.range_noise_m = 0.0;  // visibility is a property of the world, not of one noisy scan
    lidars_.push_back(std::make_unique<sim::SimLidar>(world, l.mount, p, 0, 0));
    ids_.resize(std::max<std::size_t>(ids_.size(), static_cast<std::size_t>(p.beams)));
  }
  shapes_.reserve(world.max_shapes());
}

const std::vector<GtObject>& GroundTruth::at(double t_s) {
  objects_.clear();
  const Pose2D T_base_world = inverse(world_.robot_pose(t_s));
  const double c = std::cos(T_base_world.yaw_rad);
  const double s = std::sin(T_base_world.yaw_rad);
  auto to_base = [&](double x, double y) {
    return std::pair{T_base_world.x_m + c * x - s * y, T_base_world.y_m + s * x + c * y};
  };

  std::map<std::uint32_t, int> hits;
  if (params_.min_visible_hits > 0) {
    for (const auto& lidar : lidars_) {
      const std::size_t n = lidar->hit_objects(t_s, ids_);
      for (std::size_t i = 0; i < n; ++i) ++hits[ids_[i]];
    }
  }
  // Footprints in the base frame, and whether any part of an object comes within reach.
  world_.shapes_at(t_s, shapes_);
  const double reach = params_.region_half_m + params_.dont_care_margin_m;
  std::map<std::uint32_t, std::vector<sim::Shape>> footprints;
  std::map<std::uint32_t, bool> near;
  for (const sim::Shape& sh : shapes_) {
    sim::Shape b = sh;
    const auto [x, y] = to_base(sh.cx_m, sh.cy_m);
    b.cx_m = x;
    b.cy_m = y;
    b.yaw_rad = sh.yaw_rad + T_base_world.yaw_rad;
    const double extent =
        b.kind == sim::Shape::Kind::kCircle ? b.radius_m : std::hypot(b.half_x_m, b.half_y_m);
    if (std::abs(x) - extent <= reach && std::abs(y) - extent <= reach) near[sh.object_id] = true;
    footprints[sh.object_id].push_back(b);
  }
  for (const sim::TruthObject& o : world_.truth_at(t_s)) {
    const auto [x, y] = to_base(o.x_m, o.y_m);
    const bool point_in_reach = std::abs(x) <= reach && std::abs(y) <= reach;
    if (!point_in_reach && !near[o.id]) continue;  // no part of it can be tracked
    GtObject g;
    g.id = o.id;
    g.cls = o.dynamic ? ObjectClass::kDynamic : ObjectClass::kStatic;
    g.x_m = x;
    g.y_m = y;
    const bool in_region =
        std::abs(x) <= params_.region_half_m && std::abs(y) <= params_.region_half_m;
    const auto h = hits.find(o.id);
    const bool visible =
        params_.min_visible_hits <= 0 || (h != hits.end() && h->second >= params_.min_visible_hits);
    g.evaluated = in_region && visible;
    if (in_region && !visible) ++hidden_;
    objects_.push_back(std::move(g));
  }
  for (GtObject& g : objects_) g.footprint = std::move(footprints[g.id]);
  return objects_;
}

}  // namespace safetrack::eval
