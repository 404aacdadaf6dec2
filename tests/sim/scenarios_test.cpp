// The scenario library (drivers/sim): every scenario's ground truth agrees with its shapes and is
// deterministic; each new scenario does what its name says; the sensor realism options.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <set>
#include <string>
#include <vector>

#include "safetrack/core/pose2d.hpp"
#include "safetrack/drivers/sim/sim_lidar.hpp"
#include "safetrack/drivers/sim/sim_odometry.hpp"
#include "safetrack/drivers/sim/sim_world.hpp"

namespace safetrack::sim {
namespace {

constexpr double kPi = std::numbers::pi;

struct P {
  double x, y;
};

/// Points on a shape's outline in the plane (circles: 32 points; boxes: the corners).
void outline(const Shape& s, std::vector<P>& out) {
  if (s.kind == Shape::Kind::kCircle) {
    for (int k = 0; k < 32; ++k) {
      const double a = 2.0 * kPi * k / 32;
      out.push_back({s.cx_m + s.radius_m * std::cos(a), s.cy_m + s.radius_m * std::sin(a)});
    }
    return;
  }
  const double c = std::cos(s.yaw_rad);
  const double sn = std::sin(s.yaw_rad);
  for (const double sx : {-1.0, 1.0}) {
    for (const double sy : {-1.0, 1.0}) {
      const double lx = sx * s.half_x_m;
      const double ly = sy * s.half_y_m;
      out.push_back({s.cx_m + c * lx - sn * ly, s.cy_m + sn * lx + c * ly});
    }
  }
}

/// Convex hull (Andrew's monotone chain), counter-clockwise.
std::vector<P> hull(std::vector<P> pts) {
  std::sort(pts.begin(), pts.end(), [](P a, P b) { return a.x != b.x ? a.x < b.x : a.y < b.y; });
  if (pts.size() < 3) return pts;
  auto cross = [](P o, P a, P b) { return (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x); };
  std::vector<P> h(2 * pts.size());
  std::size_t k = 0;
  for (const P& p : pts) {
    while (k >= 2 && cross(h[k - 2], h[k - 1], p) <= 0) --k;
    h[k++] = p;
  }
  for (std::size_t i = pts.size() - 1, t = k + 1; i-- > 0;) {
    while (k >= t && cross(h[k - 2], h[k - 1], pts[i]) <= 0) --k;
    h[k++] = pts[i];
  }
  h.resize(k - 1);
  return h;
}

bool inside(const std::vector<P>& h, P p, double tol) {
  for (std::size_t i = 0; i < h.size(); ++i) {
    const P a = h[i];
    const P b = h[(i + 1) % h.size()];
    const double len = std::hypot(b.x - a.x, b.y - a.y);
    if ((b.x - a.x) * (p.y - a.y) - (b.y - a.y) * (p.x - a.x) < -tol * len) return false;
  }
  return true;
}

std::map<std::uint32_t, std::vector<Shape>> shapes_by_object(const SimWorld& w, double t) {
  std::vector<Shape> shapes;
  w.shapes_at(t, shapes);
  std::map<std::uint32_t, std::vector<Shape>> by;
  for (const Shape& s : shapes) by[s.object_id].push_back(s);
  return by;
}

SimWorld world_of(std::string_view name) {
  return SimWorld::from_scenario(name).value();
}

const TruthObject* find(const std::vector<TruthObject>& truth, std::uint32_t id) {
  for (const TruthObject& o : truth) {
    if (o.id == id) return &o;
  }
  return nullptr;
}

// Every scenario builds, is described, and at every sampled time each truth object lies inside
// the convex hull of its own shapes, and every shape belongs to a truth object.
TEST(Scenarios, TruthLiesInsideItsShapesHull) {
  for (const std::string_view name : SimWorld::scenario_names()) {
    SCOPED_TRACE(std::string(name));
    const SimWorld w = world_of(name);
    EXPECT_FALSE(SimWorld::scenario_description(name).empty());
    for (double t = 0.0; t < 40.0; t += 0.73) {
      const auto truth = w.truth_at(t);
      const auto by = shapes_by_object(w, t);
      EXPECT_EQ(truth.size(), by.size()) << "t=" << t;
      for (const TruthObject& o : truth) {
        const auto it = by.find(o.id);
        ASSERT_NE(it, by.end()) << o.id;
        std::vector<P> pts;
        for (const Shape& s : it->second) outline(s, pts);
        EXPECT_TRUE(inside(hull(pts), {o.x_m, o.y_m}, 1e-9))
            << "object " << o.id << " (" << o.label << ") at t=" << t;
      }
    }
  }
}

// The same scenario built twice is the same world: truth and shapes at every time, equal.
TEST(Scenarios, AreDeterministic) {
  for (const std::string_view name : SimWorld::scenario_names()) {
    SCOPED_TRACE(std::string(name));
    const SimWorld a = world_of(name);
    const SimWorld b = world_of(name);
    std::vector<Shape> sa;
    std::vector<Shape> sb;
    for (double t = 0.0; t < 30.0; t += 1.3) {
      a.shapes_at(t, sa);
      b.shapes_at(t, sb);
      ASSERT_EQ(sa.size(), sb.size());
      for (std::size_t i = 0; i < sa.size(); ++i) {
        EXPECT_EQ(sa[i].cx_m, sb[i].cx_m);
        EXPECT_EQ(sa[i].cy_m, sb[i].cy_m);
        EXPECT_EQ(sa[i].object_id, sb[i].object_id);
      }
      EXPECT_LE(sa.size(), a.max_shapes());
    }
  }
}

// A lidar scan is a function of (scenario, mount, params, seed, time): equal for equal seeds, not
// for different ones; with divergence on too.
TEST(Scenarios, ScansAreDeterministicForASeed) {
  const SimWorld w = world_of("crowd");
  SimLidarParams params;
  params.beam_divergence_rad = 0.01;
  const LidarMount mount{0.4, 0.3, 0.2, kPi / 4};
  SimLidar a(w, mount, params, 0, 7);
  SimLidar b(w, mount, params, 0, 7);
  SimLidar c(w, mount, params, 0, 8);
  std::vector<ObstaclePoint> pa(2000);
  std::vector<ObstaclePoint> pb(2000);
  std::vector<ObstaclePoint> pc(2000);
  bool truncated = false;
  for (double t = 0.0; t < 5.0; t += 0.5) {
    const std::size_t na = a.scan(t, pa, &truncated);
    const std::size_t nb = b.scan(t, pb, &truncated);
    const std::size_t nc = c.scan(t, pc, &truncated);
    ASSERT_EQ(na, nb);
    for (std::size_t i = 0; i < na; ++i) {
      EXPECT_EQ(pa[i].x_m, pb[i].x_m);
      EXPECT_EQ(pa[i].y_m, pb[i].y_m);
    }
    bool differs = nc != na;
    for (std::size_t i = 0; !differs && i < na; ++i) differs = pa[i].x_m != pc[i].x_m;
    EXPECT_TRUE(differs) << "t=" << t;
  }
}

// table_stop: the person passes the table, then stands still 0.35 m from its edge for 12 s.
TEST(Scenarios, TableStopPersonStandsNextToTheTable) {
  const SimWorld w = world_of("table_stop");
  int standing = 0;
  for (double t = 12.0; t < 23.0; t += 0.1) {
    const auto truth_now = w.truth_at(t);  // keep it alive: find() points into it
    const TruthObject* p = find(truth_now, 1);
    ASSERT_NE(p, nullptr);
    EXPECT_FALSE(p->is_moving) << t;
    EXPECT_TRUE(p->dynamic);
    EXPECT_NEAR(p->x_m, 2.6, 1e-9);
    EXPECT_NEAR(p->y_m, -1.65, 1e-9);
    ++standing;
  }
  EXPECT_GT(standing, 100);
  EXPECT_TRUE(find(w.truth_at(5.0), 1)->is_moving);   // walking past
  EXPECT_TRUE(find(w.truth_at(26.0), 1)->is_moving);  // walking away
  EXPECT_FALSE(find(w.truth_at(5.0), 100)->dynamic);  // the table
}

// walk_together: side by side 0.45 m apart while together, more than 5 m apart when parted.
TEST(Scenarios, WalkTogetherWalkSideBySideThenPart) {
  const SimWorld w = world_of("walk_together");
  auto gap = [&](double t) {
    const auto truth = w.truth_at(t);
    const TruthObject* a = find(truth, 1);
    const TruthObject* b = find(truth, 2);
    return std::hypot(a->x_m - b->x_m, a->y_m - b->y_m);
  };
  for (double t = 0.0; t < 5.9; t += 0.2) EXPECT_NEAR(gap(t), 0.45, 1e-9) << t;
  EXPECT_GT(gap(5.9 + 4.5), 5.0);  // 6.5 m together, then 5 m apart at 1.1 m/s
  // Next lap: together again.
  EXPECT_NEAR(gap(23.0 / 1.1 + 2.0), 0.45, 1e-9);
}

// carry_box: the box moves with the person, in front of them along the walking direction.
TEST(Scenarios, CarryBoxMovesWithThePerson) {
  const SimWorld w = world_of("carry_box");
  for (double t = 0.5; t < 30.0; t += 1.1) {
    const auto by = shapes_by_object(w, t);
    const auto& shapes = by.at(1);
    ASSERT_EQ(shapes.size(), 4U);  // two legs, torso, box
    const Shape& torso = shapes[2];
    const Shape& box = shapes[3];
    EXPECT_EQ(box.kind, Shape::Kind::kBox);
    EXPECT_NEAR(std::hypot(box.cx_m - torso.cx_m, box.cy_m - torso.cy_m), 0.38, 1e-9);
    const auto truth_now = w.truth_at(t);  // keep it alive: find() points into it
    const TruthObject* p = find(truth_now, 1);
    // In front: the box lies along the velocity from the torso.
    if (p->is_moving) {
      EXPECT_GT((box.cx_m - torso.cx_m) * p->vx_mps + (box.cy_m - torso.cy_m) * p->vy_mps, 0.3);
    }
    EXPECT_EQ(p->label, "person_carrying_box");
  }
}

// forklift: a rigid vehicle whose body turns with its path through a full turn per lap, with a
// loading stop, and never closer than 0.8 m to the robot's centre.
TEST(Scenarios, ForkliftDrivesAndTurns) {
  const SimWorld w = world_of("forklift");
  double min_heading = 10.0;
  double max_heading = -10.0;
  bool stopped = false;
  for (double t = 0.0; t < 20.0; t += 0.05) {
    const auto by = shapes_by_object(w, t);
    const auto& body = by.at(50);
    ASSERT_EQ(body.size(), 3U);
    min_heading = std::min(min_heading, body[0].yaw_rad);
    max_heading = std::max(max_heading, body[0].yaw_rad);
    const auto truth_now = w.truth_at(t);  // keep it alive: find() points into it
    const TruthObject* f = find(truth_now, 50);
    ASSERT_NE(f, nullptr);
    EXPECT_EQ(f->label, "forklift");
    EXPECT_TRUE(f->dynamic);
    if (!f->is_moving) stopped = true;
    EXPECT_GT(std::hypot(f->x_m, f->y_m), 0.8);
  }
  EXPECT_GT(max_heading - min_heading, 1.5 * kPi);  // turns all the way round
  EXPECT_TRUE(stopped);
}

// crowd: fifteen people, all dynamic, none ever within 0.9 m of the robot's centre.
TEST(Scenarios, CrowdHasFifteenPeopleAroundTheRobot) {
  const SimWorld w = world_of("crowd");
  const auto truth = w.truth_at(5.0);
  int people = 0;
  for (const TruthObject& o : truth) people += o.label == "person" ? 1 : 0;
  EXPECT_EQ(people, 15);
  for (double t = 0.0; t < 60.0; t += 0.25) {
    for (const TruthObject& o : w.truth_at(t)) {
      if (o.dynamic) {
        EXPECT_GT(std::hypot(o.x_m, o.y_m), 0.9) << o.id << " t=" << t;
      }
    }
  }
}

// hundreds: several hundred objects, static and moving.
TEST(Scenarios, HundredsHasSeveralHundredObjects) {
  const SimWorld w = world_of("hundreds");
  const auto truth = w.truth_at(10.0);
  int dynamic = 0;
  int moving = 0;
  for (const TruthObject& o : truth) {
    dynamic += o.dynamic ? 1 : 0;
    moving += o.is_moving ? 1 : 0;
  }
  EXPECT_GE(truth.size(), 300U);
  EXPECT_GE(dynamic, 50);
  EXPECT_GE(moving, 30);
  EXPECT_GE(static_cast<int>(truth.size()) - dynamic, 250);
}

// Truth velocities are the derivative of truth positions (away from turns and stops).
TEST(Scenarios, TruthVelocityMatchesMotion) {
  for (const std::string_view name : SimWorld::scenario_names()) {
    SCOPED_TRACE(std::string(name));
    const SimWorld w = world_of(name);
    int checked = 0;
    for (double t = 1.0; t < 30.0; t += 0.9) {
      const auto a = w.truth_at(t);
      const auto b = w.truth_at(t + 1e-3);
      for (const TruthObject& o : a) {
        const TruthObject* q = find(b, o.id);
        if (q == nullptr || q->vx_mps != o.vx_mps || q->vy_mps != o.vy_mps) continue;  // a turn
        EXPECT_NEAR((q->x_m - o.x_m) / 1e-3, o.vx_mps, 1e-6) << o.id << " t=" << t;
        EXPECT_NEAR((q->y_m - o.y_m) / 1e-3, o.vy_mps, 1e-6) << o.id << " t=" << t;
        ++checked;
      }
    }
    EXPECT_GT(checked, 10);
  }
}

// walk_around: the person walks through each lidar's field of view and out of it.
TEST(Scenarios, WalkAroundPassesThroughEveryFieldOfView) {
  const SimWorld w = world_of("walk_around");
  SimLidar front(w, {0.4, 0.3, 0.2, kPi / 4}, SimLidarParams{}, 0, 1);
  SimLidar rear(w, {-0.4, -0.3, 0.2, -3 * kPi / 4}, SimLidarParams{}, 0, 2);
  std::vector<std::uint32_t> ids(1000);
  int seen_front = 0;
  int seen_rear = 0;
  int seen_by_one_only = 0;
  const double lap_s = 2.0 * kPi * 2.2;
  for (double t = 0.0; t < lap_s; t += 0.1) {
    auto sees = [&](SimLidar& l) {
      const std::size_t n = l.hit_objects(t, ids);
      return std::count(ids.begin(), ids.begin() + static_cast<std::ptrdiff_t>(n), 1U) > 0;
    };
    const bool f = sees(front);
    const bool r = sees(rear);
    seen_front += f ? 1 : 0;
    seen_rear += r ? 1 : 0;
    seen_by_one_only += f != r ? 1 : 0;
  }
  EXPECT_GT(seen_front, 20);
  EXPECT_GT(seen_rear, 20);
  EXPECT_GT(seen_by_one_only, 20);  // out of one field of view while in the other
}

// Beam divergence: a thin post just beside a beam's centre line is missed by an ideal ray and hit
// by a divergent beam; without divergence (the default) scans equal plain ray casting.
TEST(SimLidarRealism, BeamDivergenceWidensTheBeam) {
  Shape post;
  post.kind = Shape::Kind::kCircle;
  post.cx_m = 10.0;
  post.cy_m = 0.06;  // its edge 4 cm off the beam axis
  post.radius_m = 0.02;
  post.z_max_m = 1.0;
  const SimWorld world(RobotMotion{}, {StaticObject{9, "post", {post}}}, {});
  SimLidarParams params;
  params.range_noise_m = 0.0;
  params.beams = 1;  // one beam straight ahead
  params.fov_rad = 0.0;
  std::vector<float> r(1);
  SimLidar ideal(world, LidarMount{0, 0, 0.2, 0.0}, params, 0, 1);
  ASSERT_EQ(ideal.ranges(0.0, r), 1U);
  EXPECT_TRUE(std::isinf(r[0]));
  params.beam_divergence_rad = 0.01;  // 10 cm wide at 10 m
  SimLidar divergent(world, LidarMount{0, 0, 0.2, 0.0}, params, 0, 1);
  ASSERT_EQ(divergent.ranges(0.0, r), 1U);
  EXPECT_NEAR(r[0], 9.98, 0.01);
}

// hit_objects names what each beam hits and leaves the noisy scans unchanged.
TEST(SimLidarRealism, HitObjectsNamesObjectsAndConsumesNoNoise) {
  const SimWorld w = world_of("static_only");
  SimLidar a(w, {0.4, 0.3, 0.2, kPi / 4}, SimLidarParams{}, 0, 3);
  SimLidar b(w, {0.4, 0.3, 0.2, kPi / 4}, SimLidarParams{}, 0, 3);
  std::vector<std::uint32_t> ids(1000);
  const std::size_t n = a.hit_objects(1.0, ids);
  ASSERT_GT(n, 10U);
  const std::set<std::uint32_t> furniture{100, 101, 102, 103};
  for (std::size_t i = 0; i < n; ++i) EXPECT_EQ(furniture.count(ids[i]), 1U) << ids[i];
  std::vector<ObstaclePoint> pa(1000);
  std::vector<ObstaclePoint> pb(1000);
  bool truncated = false;
  const std::size_t na = a.scan(1.0, pa, &truncated);
  const std::size_t nb = b.scan(1.0, pb, &truncated);
  ASSERT_EQ(na, nb);
  for (std::size_t i = 0; i < na; ++i) EXPECT_EQ(pa[i].x_m, pb[i].x_m);
}

// Odometry: without noise it is the true pose; with noise it is deterministic for a seed,
// different for another seed, drifts a plausible amount while driving and not at all standing.
TEST(SimOdometryTest, NoisyOdometryIsDeterministicAndPlausible) {
  const SimWorld crossing = world_of("crossing");
  OdometryNoiseParams none;
  none.translation_sigma_m_per_sqrt_m = 0.0;
  none.yaw_sigma_rad_per_sqrt_rad = 0.0;
  none.yaw_sigma_rad_per_sqrt_m = 0.0;
  SimOdometry exact(crossing, none, 1);
  for (double t = 0.0; t < 10.0; t += 0.37) {
    const Pose2D o = exact.pose(t);
    const Pose2D p = crossing.robot_pose(t);
    EXPECT_NEAR(o.x_m, p.x_m, 1e-9);
    EXPECT_NEAR(o.y_m, p.y_m, 1e-9);
  }
  SimOdometry a(crossing, OdometryNoiseParams{}, 5);
  SimOdometry b(crossing, OdometryNoiseParams{}, 5);
  SimOdometry c(crossing, OdometryNoiseParams{}, 6);
  const Pose2D a20 = a.pose(20.0);  // 10 m driven
  const Pose2D b20 = b.pose(20.0);
  EXPECT_EQ(a20.x_m, b20.x_m);
  EXPECT_EQ(a20.yaw_rad, b20.yaw_rad);
  EXPECT_NE(c.pose(20.0).x_m, a20.x_m);
  // Going back in time restarts with the same seed: the same pose again.
  const Pose2D a5 = a.pose(5.0);
  EXPECT_EQ(b.pose(5.0).x_m, a5.x_m);
  const Pose2D truth = crossing.robot_pose(20.0);
  const double err = std::hypot(a20.x_m - truth.x_m, a20.y_m - truth.y_m);
  EXPECT_GT(err, 0.0);
  EXPECT_LT(err, 0.5);  // sigma after 10 m: about 0.03 m per axis plus the heading's effect
  // Standing still: no drift at all.
  const SimWorld still = world_of("walk_around");
  SimOdometry s(still, OdometryNoiseParams{}, 5);
  const Pose2D p = s.pose(30.0);
  EXPECT_EQ(p.x_m, 0.0);
  EXPECT_EQ(p.y_m, 0.0);
  EXPECT_EQ(p.yaw_rad, 0.0);
}

// The robot of the new safety scenarios: a 0.8 m x 0.6 m platform, base origin at its centre.
constexpr double kPlatformHalfY = 0.3;

/// How far a shape reaches towards the line y = 0 (the robot's path in the scenarios below, where
/// the robot drives along +x at heading 0): |y| of its nearest point. Boxes must be axis-aligned.
double lateral_extent(const Shape& s) {
  if (s.kind == Shape::Kind::kCircle) return std::abs(s.cy_m) - s.radius_m;
  EXPECT_EQ(s.yaw_rad, 0.0);
  return std::abs(s.cy_m) - s.half_y_m;
}

// handover: the robot stands; the person walks up to its left side level with the arm (x = 0.15),
// stands 5 s with the body 0.5-0.6 m from the platform edge, then leaves; never closer.
TEST(Scenarios, HandoverPersonStandsBesideTheArm) {
  const SimWorld w = world_of("handover");
  int standing = 0;
  for (double t = 0.0; t < 40.0; t += 0.05) {
    const Pose2D robot = w.robot_pose(t);
    EXPECT_EQ(robot.x_m, 0.0);
    EXPECT_EQ(robot.yaw_rad, 0.0);
    const auto by = shapes_by_object(w, t);
    if (by.count(1) == 0) continue;
    double gap = 1e9;
    for (const Shape& s : by.at(1)) gap = std::min(gap, lateral_extent(s) - kPlatformHalfY);
    EXPECT_GE(gap, 0.5 - 1e-9) << t;       // closest while standing
    const auto truth_now = w.truth_at(t);  // keep it alive: find() points into it
    const TruthObject* p = find(truth_now, 1);
    ASSERT_NE(p, nullptr);
    if (t > 5.0 && t < 9.5) {
      EXPECT_FALSE(p->is_moving) << t;
      EXPECT_NEAR(p->x_m, 0.15, 1e-9);
      EXPECT_GT(p->y_m, 0.0);  // the left side
      EXPECT_LE(gap, 0.6) << t;
      ++standing;
    }
  }
  EXPECT_GT(standing, 80);
  EXPECT_TRUE(find(w.truth_at(2.0), 1)->is_moving);   // walking up
  EXPECT_TRUE(find(w.truth_at(11.0), 1)->is_moving);  // leaving
  const auto later = w.truth_at(20.0);
  EXPECT_GT(std::hypot(find(later, 1)->x_m, find(later, 1)->y_m), 4.0);  // gone away
}

// walk_past: the robot drives straight at 0.5 m/s; the person walks the other way on y = 2.5 m,
// never towards the robot's path, and is level with the robot at about 6.5 s.
TEST(Scenarios, WalkPastStaysOnAParallelLine) {
  const SimWorld w = world_of("walk_past");
  EXPECT_EQ(w.robot_twist(0.0).vx_mps, 0.5);
  EXPECT_EQ(w.robot_twist(0.0).wz_radps, 0.0);
  double min_dx = 1e9;
  double t_level = -1.0;
  for (double t = 0.0; t < 15.5; t += 0.05) {
    const Pose2D robot = w.robot_pose(t);
    EXPECT_EQ(robot.y_m, 0.0);
    const auto truth_now = w.truth_at(t);  // keep it alive: find() points into it
    const TruthObject* p = find(truth_now, 1);
    ASSERT_NE(p, nullptr);
    EXPECT_NEAR(p->y_m, 2.5, 1e-9) << t;
    EXPECT_NEAR(p->vy_mps, 0.0, 1e-12);
    EXPECT_LT(p->vx_mps, 0.0);  // the other way
    const auto by = shapes_by_object(w, t);
    for (const Shape& s : by.at(1)) EXPECT_GT(lateral_extent(s) - kPlatformHalfY, 2.0);
    if (std::abs(p->x_m - robot.x_m) < min_dx) {
      min_dx = std::abs(p->x_m - robot.x_m);
      t_level = t;
    }
  }
  EXPECT_LT(min_dx, 0.1);  // it does pass the robot
  EXPECT_NEAR(t_level, 6.5, 0.1);
}

// clutter: nothing moves; the robot drives 6 m at 0.2 m/s inside an aisle whose objects on both
// sides come exactly to 1 m from its sides, and nothing stands in its way.
TEST(Scenarios, ClutterAisleIsOneMetreClearOnBothSides) {
  const SimWorld w = world_of("clutter");
  EXPECT_NEAR(w.robot_twist(0.0).vx_mps, 0.2, 1e-12);
  std::vector<Shape> shapes;
  w.shapes_at(0.0, shapes);
  ASSERT_GE(shapes.size(), 22U);
  double nearest_left = 1e9;
  double nearest_right = 1e9;
  double aisle_min_x = 1e9;
  double aisle_max_x = -1e9;
  for (const Shape& s : shapes) {
    const double clearance = lateral_extent(s) - kPlatformHalfY;
    EXPECT_GE(clearance, 1.0 - 1e-9) << s.object_id;
    double& nearest = s.cy_m > 0.0 ? nearest_left : nearest_right;
    nearest = std::min(nearest, clearance);
    aisle_min_x = std::min(aisle_min_x, s.cx_m);
    aisle_max_x = std::max(aisle_max_x, s.cx_m);
  }
  EXPECT_NEAR(nearest_left, 1.0, 1e-9);
  EXPECT_NEAR(nearest_right, 1.0, 1e-9);
  for (double t = 0.0; t <= 30.0; t += 0.5) {
    for (const TruthObject& o : w.truth_at(t)) EXPECT_FALSE(o.dynamic) << o.id;
    const Pose2D robot = w.robot_pose(t);
    EXPECT_GT(robot.x_m - 0.4, aisle_min_x) << t;  // inside the aisle all the time
    EXPECT_LT(robot.x_m + 0.4, aisle_max_x) << t;
  }
}

}  // namespace
}  // namespace safetrack::sim
