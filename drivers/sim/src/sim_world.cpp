#include "safetrack/drivers/sim/sim_world.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>

namespace safetrack::sim {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kLegRadius = 0.06;
constexpr double kLegLateral = 0.10;  // half the distance between the feet [m]
constexpr double kStride = 0.70;      // one full gait cycle [m]
constexpr double kLegSwing = 0.15;    // foot excursion from the hip [m]
constexpr double kTorsoRadius = 0.17;

Shape circle(double x, double y, double r, double z0, double z1, std::uint32_t id) {
  Shape s;
  s.kind = Shape::Kind::kCircle;
  s.cx_m = x;
  s.cy_m = y;
  s.radius_m = r;
  s.z_min_m = z0;
  s.z_max_m = z1;
  s.object_id = id;
  return s;
}

Shape box(double x, double y, double hx, double hy, double yaw, double z0, double z1,
          std::uint32_t id) {
  Shape s;
  s.kind = Shape::Kind::kBox;
  s.cx_m = x;
  s.cy_m = y;
  s.half_x_m = hx;
  s.half_y_m = hy;
  s.yaw_rad = yaw;
  s.z_min_m = z0;
  s.z_max_m = z1;
  s.object_id = id;
  return s;
}

/// A table: four legs the floor lidars see, and a top the depth cameras see.
StaticObject table(std::uint32_t id, double x, double y, double hx, double hy) {
  StaticObject o{id, "table", {}};
  for (const double sx : {-1.0, 1.0}) {
    for (const double sy : {-1.0, 1.0}) {
      o.shapes.push_back(circle(x + sx * (hx - 0.05), y + sy * (hy - 0.05), 0.03, 0.0, 0.72, id));
    }
  }
  o.shapes.push_back(box(x, y, hx, hy, 0.0, 0.72, 0.75, id));
  return o;
}

StaticObject solid(std::uint32_t id, std::string label, double x, double y, double hx, double hy,
                   double yaw, double height) {
  return StaticObject{id, std::move(label), {box(x, y, hx, hy, yaw, 0.0, height, id)}};
}

std::vector<Waypoint> circle_path(double cx, double cy, double r, int n) {
  std::vector<Waypoint> path;
  for (int i = 0; i < n; ++i) {
    const double a = 2.0 * kPi * i / n;
    path.push_back({cx + r * std::cos(a), cy + r * std::sin(a), 0.0});
  }
  return path;
}

constexpr std::array<std::string_view, 3> kScenarioNames{"walk_around", "crossing", "static_only"};

std::vector<StaticObject> furniture() {
  return {table(100, 2.6, -2.4, 0.6, 0.4), solid(101, "cabinet", -3.0, -2.2, 0.3, 0.2, 0.35, 1.8),
          solid(102, "wall", 0.0, -5.5, 5.0, 0.05, 0.0, 2.5),
          solid(103, "box", -2.5, 3.0, 0.25, 0.25, 0.0, 0.5)};
}

}  // namespace

std::span<const std::string_view> SimWorld::scenario_names() {
  return kScenarioNames;
}

Expected<SimWorld, std::string> SimWorld::from_scenario(std::string_view name) {
  if (name == "walk_around") {
    // The paper's key demonstration: a person walks all the way around the stationary robot,
    // through each lidar's field of view, while a second person walks by and back.
    std::vector<Walker> walkers{
        Walker{1, circle_path(0.0, 0.0, 2.2, 32), 1.0, 0.0, true},
        Walker{2, {{-4.5, 4.2, 0.0}, {4.5, 4.2, 1.0}, {-4.5, 4.2, 1.0}}, 1.2, 1.0, true},
    };
    return SimWorld(RobotMotion{}, furniture(), std::move(walkers));
  }
  if (name == "crossing") {
    // The robot drives forward at 0.5 m/s while a person crosses its path ahead of it.
    RobotMotion robot{Pose2D{-3.0, 0.0, 0.0}, Twist2D{0.5, 0.0, 0.0}};
    std::vector<Walker> walkers{
        Walker{1, {{1.0, -4.0, 0.0}, {1.0, 4.0, 2.0}, {1.0, -4.0, 2.0}}, 1.2, 0.5, true},
    };
    return SimWorld(robot, furniture(), std::move(walkers));
  }
  if (name == "static_only") {
    return SimWorld(RobotMotion{}, furniture(), {});
  }
  std::string known;
  for (const auto n : kScenarioNames) known += (known.empty() ? "" : ", ") + std::string(n);
  return Unexpected{"unknown scenario '" + std::string(name) + "' (known: " + known + ")"};
}

SimWorld::SimWorld(RobotMotion robot, std::vector<StaticObject> statics,
                   std::vector<Walker> walkers)
    : robot_(robot), statics_(std::move(statics)), walkers_(std::move(walkers)) {}

Pose2D SimWorld::robot_pose(double t_s) const {
  const Pose2D& p0 = robot_.start;
  const Twist2D& v = robot_.twist;
  if (std::abs(v.wz_radps) < 1e-9) {
    const double c = std::cos(p0.yaw_rad);
    const double s = std::sin(p0.yaw_rad);
    return {p0.x_m + (c * v.vx_mps - s * v.vy_mps) * t_s,
            p0.y_m + (s * v.vx_mps + c * v.vy_mps) * t_s, p0.yaw_rad};
  }
  // Constant twist: exact integration along the arc.
  const double yaw = p0.yaw_rad + v.wz_radps * t_s;
  const double w = v.wz_radps;
  const double dx = (std::sin(yaw) - std::sin(p0.yaw_rad)) / w;
  const double dy = (std::cos(p0.yaw_rad) - std::cos(yaw)) / w;
  const double ex = (std::cos(yaw) - std::cos(p0.yaw_rad)) / w;
  const double ey = (std::sin(yaw) - std::sin(p0.yaw_rad)) / w;
  return {p0.x_m + v.vx_mps * dx + v.vy_mps * ex, p0.y_m + v.vx_mps * dy + v.vy_mps * ey, yaw};
}

Twist2D SimWorld::robot_twist(double /*t_s*/) const {
  return robot_.twist;
}

SimWorld::WalkerState SimWorld::walker_state(const Walker& w, double t_s) const {
  WalkerState st{w.path.front().x_m, w.path.front().y_m, 0.0, 0.0, t_s >= w.start_s};
  if (!st.visible || w.path.size() < 2) return st;
  const std::size_t n = w.path.size();
  const std::size_t segments = w.loop ? n : n - 1;
  double cycle_s = 0.0;
  for (std::size_t i = 0; i < segments; ++i) {
    const Waypoint& a = w.path[i];
    const Waypoint& b = w.path[(i + 1) % n];
    cycle_s += std::hypot(b.x_m - a.x_m, b.y_m - a.y_m) / w.speed_mps + b.pause_s;
  }
  double local = t_s - w.start_s;
  if (w.loop) local = std::fmod(local, cycle_s);
  for (std::size_t i = 0; i < segments; ++i) {
    const Waypoint& a = w.path[i];
    const Waypoint& b = w.path[(i + 1) % n];
    const double len = std::hypot(b.x_m - a.x_m, b.y_m - a.y_m);
    const double walk_s = len / w.speed_mps;
    st.heading_rad = std::atan2(b.y_m - a.y_m, b.x_m - a.x_m);
    if (local < walk_s) {
      const double f = local / walk_s;
      st.x_m = a.x_m + f * (b.x_m - a.x_m);
      st.y_m = a.y_m + f * (b.y_m - a.y_m);
      st.speed_mps = w.speed_mps;
      return st;
    }
    local -= walk_s;
    st.x_m = b.x_m;
    st.y_m = b.y_m;
    if (local < b.pause_s) return st;  // standing at b
    local -= b.pause_s;
  }
  return st;  // a non-looping walker stays at its last waypoint
}

void SimWorld::shapes_at(double t_s, std::vector<Shape>& out) const {
  out.clear();
  for (const StaticObject& o : statics_) out.insert(out.end(), o.shapes.begin(), o.shapes.end());
  for (const Walker& w : walkers_) {
    const WalkerState st = walker_state(w, t_s);
    if (!st.visible) continue;
    const double c = std::cos(st.heading_rad);
    const double s = std::sin(st.heading_rad);
    // Gait phase from the distance walked; a standing person has both feet level.
    const double swing =
        st.speed_mps > 0.0 ? kLegSwing * std::sin(2.0 * kPi * (t_s * st.speed_mps) / kStride) : 0.0;
    for (const double side : {-1.0, 1.0}) {
      const double along = side * swing;
      const double lateral = side * kLegLateral;
      out.push_back(circle(st.x_m + c * along - s * lateral, st.y_m + s * along + c * lateral,
                           kLegRadius, 0.0, 0.85, w.id));
    }
    out.push_back(circle(st.x_m, st.y_m, kTorsoRadius, 0.85, 1.75, w.id));
  }
}

std::size_t SimWorld::max_shapes() const {
  std::size_t n = 3 * walkers_.size();
  for (const StaticObject& o : statics_) n += o.shapes.size();
  return n;
}

std::vector<TruthObject> SimWorld::truth_at(double t_s) const {
  std::vector<TruthObject> truth;
  for (const StaticObject& o : statics_) {
    double x = 0.0;
    double y = 0.0;
    for (const Shape& s : o.shapes) {
      x += s.cx_m;
      y += s.cy_m;
    }
    const auto n = static_cast<double>(o.shapes.size());
    truth.push_back({o.id, o.label, x / n, y / n, 0.0, 0.0, false});
  }
  for (const Walker& w : walkers_) {
    const WalkerState st = walker_state(w, t_s);
    if (!st.visible) continue;
    truth.push_back({w.id, "person", st.x_m, st.y_m, st.speed_mps * std::cos(st.heading_rad),
                     st.speed_mps * std::sin(st.heading_rad), st.speed_mps > 0.0});
  }
  return truth;
}

double raycast(std::span<const Shape> shapes, double ox, double oy, double dx, double dy, double z,
               double max_range_m) {
  double best = std::numeric_limits<double>::infinity();
  for (const Shape& s : shapes) {
    if (z < s.z_min_m || z > s.z_max_m) continue;
    if (s.kind == Shape::Kind::kCircle) {
      // |o + r d - c|^2 = R^2, with |d| = 1.
      const double fx = ox - s.cx_m;
      const double fy = oy - s.cy_m;
      const double b = fx * dx + fy * dy;
      const double c = fx * fx + fy * fy - s.radius_m * s.radius_m;
      const double disc = b * b - c;
      if (disc < 0.0) continue;
      const double root = std::sqrt(disc);
      double r = -b - root;
      if (r < 0.0) r = -b + root;  // origin inside the circle
      if (r >= 0.0 && r < best) best = r;
    } else {
      // Slab test in the box's own frame.
      const double c = std::cos(s.yaw_rad);
      const double sn = std::sin(s.yaw_rad);
      const double lx = c * (ox - s.cx_m) + sn * (oy - s.cy_m);
      const double ly = -sn * (ox - s.cx_m) + c * (oy - s.cy_m);
      const double ldx = c * dx + sn * dy;
      const double ldy = -sn * dx + c * dy;
      double t0 = 0.0;
      double t1 = max_range_m;
      bool miss = false;
      for (const auto& [o, d, h] :
           {std::array{lx, ldx, s.half_x_m}, std::array{ly, ldy, s.half_y_m}}) {
        if (std::abs(d) < 1e-12) {
          if (std::abs(o) > h) miss = true;
          continue;
        }
        double ta = (-h - o) / d;
        double tb = (h - o) / d;
        if (ta > tb) std::swap(ta, tb);
        t0 = std::max(t0, ta);
        t1 = std::min(t1, tb);
      }
      if (!miss && t0 <= t1 && t0 < best) best = t0;
    }
  }
  return best <= max_range_m ? best : std::numeric_limits<double>::infinity();
}

}  // namespace safetrack::sim
