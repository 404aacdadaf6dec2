#include "safetrack/depth/depth_sim.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

namespace safetrack::depth {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kEps = 1e-9;

/// Nearest t > 0 where o + t d enters the box [-h, h], or inf.
double hit_box(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Eigen::Vector3d& h) {
  double t0 = 0.0;
  double t1 = kInf;
  for (int a = 0; a < 3; ++a) {
    if (std::abs(d[a]) < kEps) {
      if (std::abs(o[a]) > h[a]) return kInf;
      continue;
    }
    double ta = (-h[a] - o[a]) / d[a];
    double tb = (h[a] - o[a]) / d[a];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
    if (t0 > t1) return kInf;
  }
  return t0 > kEps ? t0 : (t1 > kEps ? t1 : kInf);
}

double hit_sphere(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double r) {
  const double a = d.squaredNorm();
  const double b = o.dot(d);
  const double c = o.squaredNorm() - r * r;
  const double disc = b * b - a * c;
  if (disc < 0.0) return kInf;
  const double s = std::sqrt(disc);
  const double t0 = (-b - s) / a;
  const double t1 = (-b + s) / a;
  return t0 > kEps ? t0 : (t1 > kEps ? t1 : kInf);
}

double hit_cylinder(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double r, double hz) {
  double best = kInf;
  const double a = d.x() * d.x() + d.y() * d.y();
  if (a > kEps) {
    const double b = o.x() * d.x() + o.y() * d.y();
    const double c = o.x() * o.x() + o.y() * o.y() - r * r;
    const double disc = b * b - a * c;
    if (disc >= 0.0) {
      const double s = std::sqrt(disc);
      for (double t : {(-b - s) / a, (-b + s) / a}) {
        if (t > kEps && std::abs(o.z() + t * d.z()) <= hz) best = std::min(best, t);
      }
    }
  }
  if (std::abs(d.z()) > kEps) {
    for (double zc : {-hz, hz}) {
      const double t = (zc - o.z()) / d.z();
      const Eigen::Vector3d p = o + t * d;
      if (t > kEps && p.x() * p.x() + p.y() * p.y() <= r * r) best = std::min(best, t);
    }
  }
  return best;
}

double hit_mesh(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const robot::MeshShape& m) {
  const Eigen::Vector3d lo = m.aabb_min.cast<double>();
  const Eigen::Vector3d hi = m.aabb_max.cast<double>();
  const Eigen::Vector3d c = 0.5 * (lo + hi);
  if (!std::isfinite(hit_box(o - c, d, 0.5 * (hi - lo) + Eigen::Vector3d::Constant(1e-6)))) {
    return kInf;
  }
  double best = kInf;
  for (std::size_t i = 0; i + 2 < m.vertices.size(); i += 3) {  // Moeller-Trumbore
    const Eigen::Vector3d v0 = m.vertices[i].cast<double>();
    const Eigen::Vector3d e1 = m.vertices[i + 1].cast<double>() - v0;
    const Eigen::Vector3d e2 = m.vertices[i + 2].cast<double>() - v0;
    const Eigen::Vector3d pv = d.cross(e2);
    const double det = e1.dot(pv);
    if (std::abs(det) < 1e-12) continue;
    const double inv = 1.0 / det;
    const Eigen::Vector3d tv = o - v0;
    const double u = tv.dot(pv) * inv;
    if (u < 0.0 || u > 1.0) continue;
    const Eigen::Vector3d qv = tv.cross(e1);
    const double v = d.dot(qv) * inv;
    if (v < 0.0 || u + v > 1.0) continue;
    const double t = e2.dot(qv) * inv;
    if (t > kEps) best = std::min(best, t);
  }
  return best;
}

struct PlacedShape {
  Eigen::Isometry3d shape_T_base;
  const robot::Geometry* geometry;
  std::size_t link;
};

std::vector<PlacedShape> place_robot(const robot::RobotModel& model,
                                     std::span<const Eigen::Isometry3d> link_poses,
                                     const std::vector<bool>& rendered_links = {}) {
  std::vector<PlacedShape> shapes;
  for (std::size_t li = 0; li < model.link_count(); ++li) {
    if (!rendered_links.empty() && (li >= rendered_links.size() || !rendered_links[li])) continue;
    for (const auto& col : model.links()[li].collisions) {
      shapes.push_back({(link_poses[li] * col.origin).inverse(), &col.geometry, li});
    }
  }
  return shapes;
}

/// Nearest robot hit along origin + t dir (base frame): t, or inf; `link` gets the link hit.
double cast_robot(std::span<const PlacedShape> shapes, const Eigen::Vector3d& origin,
                  const Eigen::Vector3d& dir, std::size_t& link) {
  double best = kInf;
  for (const auto& s : shapes) {
    const Eigen::Vector3d o = s.shape_T_base * origin;
    const Eigen::Vector3d d = s.shape_T_base.linear() * dir;
    double t = kInf;
    if (const auto* b = std::get_if<robot::BoxShape>(s.geometry)) {
      t = hit_box(o, d, 0.5 * b->size);
    } else if (const auto* c = std::get_if<robot::CylinderShape>(s.geometry)) {
      t = hit_cylinder(o, d, c->radius, 0.5 * c->length);
    } else if (const auto* sp = std::get_if<robot::SphereShape>(s.geometry)) {
      t = hit_sphere(o, d, sp->radius);
    } else if (const auto* m = std::get_if<robot::MeshShape>(s.geometry)) {
      t = hit_mesh(o, d, *m);
    }
    if (t < best) {
      best = t;
      link = s.link;
    }
  }
  return best;
}

}  // namespace

void render_depth(const robot::RobotModel& model, std::span<const Eigen::Isometry3d> link_poses,
                  const Eigen::Isometry3d& base_T_camera, const CameraIntrinsics& in,
                  std::span<const SimObstacle> obstacles, const DepthSimOptions& options,
                  std::span<std::uint16_t> depth_mm, std::span<TruthLabel> labels) {
  const auto n = static_cast<std::size_t>(in.width) * static_cast<std::size_t>(in.height);
  if (depth_mm.size() != n || labels.size() != n || link_poses.size() != model.link_count()) {
    return;
  }
  const std::vector<PlacedShape> robot_shapes = place_robot(model, link_poses);
  std::vector<Eigen::Isometry3d> obstacle_inv;
  for (const auto& ob : obstacles) obstacle_inv.push_back(ob.pose.inverse());
  std::mt19937 rng(options.seed);
  std::normal_distribution<double> noise(0.0, 1.0);
  const Eigen::Vector3d origin = base_T_camera.translation();
  for (int v = 0; v < in.height; ++v) {
    for (int u = 0; u < in.width; ++u) {
      const Eigen::Vector3d dir_c((u - in.cx) / in.fx, (v - in.cy) / in.fy, 1.0);
      const Eigen::Vector3d dir = base_T_camera.linear() * dir_c;  // t is depth along z_optical
      std::size_t hit_link = 0;
      double best = cast_robot(robot_shapes, origin, dir, hit_link);
      TruthLabel label = std::isfinite(best) ? TruthLabel::kRobot : TruthLabel::kNoReturn;
      for (std::size_t k = 0; k < obstacles.size(); ++k) {
        const Eigen::Vector3d o = obstacle_inv[k] * origin;
        const Eigen::Vector3d d = obstacle_inv[k].linear() * dir;
        const Eigen::Vector3d& sz = obstacles[k].size;
        const double t = obstacles[k].kind == SimObstacle::Kind::kBox
                             ? hit_box(o, d, 0.5 * sz)
                             : hit_cylinder(o, d, 0.5 * sz.x(), 0.5 * sz.z());
        if (t < best) {
          best = t;
          label = TruthLabel::kObstacle;
        }
      }
      if (options.floor && dir.z() < -kEps) {
        const double t = -origin.z() / dir.z();
        if (t > kEps && t < best) {
          best = t;
          label = TruthLabel::kBackground;
        }
      }
      const auto i = static_cast<std::size_t>(v) * static_cast<std::size_t>(in.width) +
                     static_cast<std::size_t>(u);
      if (!(best <= options.max_range_m)) {
        depth_mm[i] = 0;
        labels[i] = TruthLabel::kNoReturn;
        continue;
      }
      double z = best;
      if (options.noise_sigma_1m > 0.0) z += options.noise_sigma_1m * z * z * noise(rng);
      depth_mm[i] = static_cast<std::uint16_t>(std::clamp(std::lround(z * 1000.0), 1L, 65535L));
      labels[i] = label;
    }
  }
}

bool render_robot_links(const robot::RobotModel& model,
                        std::span<const Eigen::Isometry3d> link_poses,
                        const Eigen::Isometry3d& base_T_camera, const CameraIntrinsics& in,
                        int stride, double max_range_m, std::span<float> depth_m,
                        std::span<std::int32_t> link, const std::vector<bool>& rendered_links) {
  if (stride < 1 || link_poses.size() != model.link_count()) return false;
  const int cols = (in.width + stride - 1) / stride;
  const int rows = (in.height + stride - 1) / stride;
  const auto n = static_cast<std::size_t>(cols) * static_cast<std::size_t>(rows);
  if (depth_m.size() != n || link.size() != n) return false;
  const std::vector<PlacedShape> shapes = place_robot(model, link_poses, rendered_links);
  const Eigen::Vector3d origin = base_T_camera.translation();
  std::size_t i = 0;
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c, ++i) {
      const Eigen::Vector3d dir_c((c * stride - in.cx) / in.fx, (r * stride - in.cy) / in.fy, 1.0);
      std::size_t hit = 0;
      const double t = cast_robot(shapes, origin, base_T_camera.linear() * dir_c, hit);
      if (t <= max_range_m) {
        depth_m[i] = static_cast<float>(t);
        link[i] = static_cast<std::int32_t>(hit);
      } else {
        depth_m[i] = 0.0F;
        link[i] = -1;
      }
    }
  }
  return true;
}

FilterScore score_filter(std::span<const TruthLabel> truth, std::span<const PixelClass> classes) {
  FilterScore s;
  const std::size_t n = std::min(truth.size(), classes.size());
  for (std::size_t i = 0; i < n; ++i) {
    if (classes[i] == PixelClass::kInvalid || classes[i] == PixelClass::kOutOfRange) continue;
    const bool removed = classes[i] == PixelClass::kRobot;
    if (truth[i] == TruthLabel::kRobot) {
      ++s.robot_pixels;
      if (!removed) ++s.robot_left;
    } else if (truth[i] == TruthLabel::kObstacle) {
      ++s.obstacle_pixels;
      if (removed) ++s.obstacle_removed;
    }
  }
  return s;
}

}  // namespace safetrack::depth
