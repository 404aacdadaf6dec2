#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "safetrack/drivers/sim/sim_lidar.hpp"
#include "safetrack/drivers/sim/sim_world.hpp"

namespace safetrack::sim {
namespace {

constexpr double kPi = std::numbers::pi;

// Ray-circle and ray-box intersections return the near face distance.
TEST(Raycast, HitsCircleAndBoxAtTheirNearFaces) {
  Shape c;
  c.kind = Shape::Kind::kCircle;
  c.cx_m = 5.0;
  c.radius_m = 0.5;
  c.z_max_m = 1.0;
  Shape b;
  b.kind = Shape::Kind::kBox;
  b.cx_m = -3.0;
  b.half_x_m = 0.5;
  b.half_y_m = 2.0;
  b.z_max_m = 1.0;
  const std::vector<Shape> shapes{c, b};
  EXPECT_NEAR(raycast(shapes, 0, 0, 1, 0, 0.5, 20), 4.5, 1e-9);
  EXPECT_NEAR(raycast(shapes, 0, 0, -1, 0, 0.5, 20), 2.5, 1e-9);
  EXPECT_TRUE(std::isinf(raycast(shapes, 0, 0, 0, 1, 0.5, 20)));
  // Above the shapes' height band nothing is hit.
  EXPECT_TRUE(std::isinf(raycast(shapes, 0, 0, 1, 0, 1.5, 20)));
  // Beyond max range nothing is hit.
  EXPECT_TRUE(std::isinf(raycast(shapes, 0, 0, 1, 0, 0.5, 4.0)));
}

// A rotated box is hit where its rotated face is.
TEST(Raycast, HitsRotatedBox) {
  Shape b;
  b.kind = Shape::Kind::kBox;
  b.cx_m = 4.0;
  b.half_x_m = 1.0;
  b.half_y_m = 0.01;
  b.yaw_rad = kPi / 2;  // a thin wall along y at x = 4
  b.z_max_m = 2.0;
  const std::vector<Shape> shapes{b};
  EXPECT_NEAR(raycast(shapes, 0, 0, 1, 0, 0.5, 20), 3.99, 1e-9);
}

// The walker of walk_around stays on its circle of radius 2.2 m and moves at 1 m/s.
TEST(SimWorld, WalkAroundPersonCirclesTheRobot) {
  auto world = SimWorld::from_scenario("walk_around");
  ASSERT_TRUE(world.has_value());
  for (double t = 0.0; t < 20.0; t += 0.37) {
    const auto truth = world->truth_at(t);
    const auto it =
        std::find_if(truth.begin(), truth.end(), [](const TruthObject& o) { return o.id == 1; });
    ASSERT_NE(it, truth.end());
    EXPECT_NEAR(std::hypot(it->x_m, it->y_m), 2.2, 0.02) << "t=" << t;
    EXPECT_NEAR(std::hypot(it->vx_mps, it->vy_mps), 1.0, 1e-9);
  }
}

// An unknown scenario name is refused with the list of known ones.
TEST(SimWorld, UnknownScenarioNamesTheKnownOnes) {
  auto world = SimWorld::from_scenario("moon_walk");
  ASSERT_FALSE(world.has_value());
  EXPECT_NE(world.error().find("walk_around"), std::string::npos);
}

// The crossing robot drives forward at its twist.
TEST(SimWorld, RobotPoseIntegratesTwist) {
  SimWorld straight(RobotMotion{Pose2D{1.0, 2.0, kPi / 2}, Twist2D{0.5, 0.0, 0.0}}, {}, {});
  const Pose2D p = straight.robot_pose(4.0);
  EXPECT_NEAR(p.x_m, 1.0, 1e-9);
  EXPECT_NEAR(p.y_m, 4.0, 1e-9);
  // A full circle at constant twist comes back to the start.
  SimWorld turning(RobotMotion{Pose2D{}, Twist2D{1.0, 0.0, 2.0 * kPi / 10.0}}, {}, {});
  const Pose2D q = turning.robot_pose(10.0);
  EXPECT_NEAR(q.x_m, 0.0, 1e-9);
  EXPECT_NEAR(q.y_m, 0.0, 1e-9);
  const Pose2D h = turning.robot_pose(5.0);  // half circle: diameter 10/pi to the left
  EXPECT_NEAR(h.y_m, 10.0 / kPi, 1e-9);
}

// A noise-free lidar at the robot centre sees a circle straight ahead at the right range, in the
// base frame, with the mounting yaw applied.
TEST(SimLidar, PointsLandOnTheShapesInTheBaseFrame) {
  Shape c;
  c.kind = Shape::Kind::kCircle;
  c.cx_m = 0.0;
  c.cy_m = 3.0;  // to the robot's left
  c.radius_m = 0.5;
  c.z_max_m = 1.0;
  SimWorld world(RobotMotion{}, {StaticObject{7, "post", {c}}}, {});
  SimLidarParams params;
  params.range_noise_m = 0.0;
  params.beams = 271;
  LidarMount mount{0.4, 0.3, 0.2, kPi / 4};
  SimLidar lidar(world, mount, params, 0, 1);
  std::vector<ObstaclePoint> out(1000);
  bool truncated = true;
  const std::size_t n = lidar.scan(0.0, out, &truncated);
  EXPECT_FALSE(truncated);
  ASSERT_GT(n, 5U);
  for (std::size_t i = 0; i < n; ++i) {
    const double d = std::hypot(out[i].x_m - 0.0, out[i].y_m - 3.0);
    EXPECT_NEAR(d, 0.5, 1e-3);  // on the circle's surface
    EXPECT_FLOAT_EQ(out[i].z_m, 0.2F);
  }
}

// A slot too small for the scan is filled and the scan marked truncated.
TEST(SimLidar, ReportsTruncationWhenTheSlotIsFull) {
  auto world = SimWorld::from_scenario("static_only");
  ASSERT_TRUE(world.has_value());
  SimLidar lidar(*world, LidarMount{}, SimLidarParams{}, 0, 1);
  std::vector<ObstaclePoint> out(10);
  const auto r = lidar.acquire(1'000'000, out);
  EXPECT_EQ(r.point_count, 10U);
  EXPECT_TRUE(r.truncated);
  EXPECT_EQ(lidar.counters().truncated, 1U);
}

}  // namespace
}  // namespace safetrack::sim

namespace safetrack::sim {
namespace {

// The raw ranges of a beam agree with the points of the same scan (noise-free).
TEST(SimLidar, RangesAgreeWithPoints) {
  auto world = SimWorld::from_scenario("static_only");
  ASSERT_TRUE(world.has_value());
  SimLidarParams params;
  params.range_noise_m = 0.0;
  params.beams = 181;
  const LidarMount mount{0.4, 0.3, 0.2, std::numbers::pi / 4};
  SimLidar a(*world, mount, params, 0, 1);
  std::vector<float> ranges(181);
  ASSERT_EQ(a.ranges(1.0, ranges), 181U);
  std::vector<ObstaclePoint> pts(181);
  bool truncated = false;
  const std::size_t n = a.scan(1.0, pts, &truncated);
  std::size_t k = 0;
  for (std::size_t i = 0; i < ranges.size(); ++i) {
    if (!std::isfinite(ranges[i])) continue;
    ASSERT_LT(k, n);
    EXPECT_NEAR(std::hypot(pts[k].x_m - mount.x_m, pts[k].y_m - mount.y_m), ranges[i], 1e-4);
    ++k;
  }
  EXPECT_EQ(k, n);
}

}  // namespace
}  // namespace safetrack::sim

namespace safetrack::sim {
namespace {

// Closed loop: the robot advanced at full speed is where the scripted robot is at that time, at
// every time in between too (scans and odometry ask for those), straight and turning.
TEST(SimWorldClosedLoop, FullSpeedFollowsTheTimeBasedPose) {
  for (const Twist2D twist : {Twist2D{0.5, 0.0, 0.0}, Twist2D{0.8, 0.1, 0.3}}) {
    const RobotMotion motion{Pose2D{-3.0, 1.0, 0.4}, twist};
    const SimWorld scripted(motion, {}, {});
    SimWorld world(motion, {}, {});
    EXPECT_FALSE(world.closed_loop());
    world.enable_closed_loop(RobotBrakingParams{0.05, 1.0});
    ASSERT_TRUE(world.closed_loop());
    // Ahead of the advanced time the pose is extrapolated with the commands given so far.
    const Pose2D ahead = world.robot_pose(0.031);
    for (int k = 1; k <= 200; ++k) {
      const double t = 0.05 * k;
      world.advance_robot(t - world.robot_time_s(), 1.0);
      EXPECT_NEAR(world.robot_time_s(), t, 1e-12);
      for (const double q : {t - 0.037, t}) {
        const Pose2D a = world.robot_pose(q);
        const Pose2D b = scripted.robot_pose(q);
        EXPECT_NEAR(a.x_m, b.x_m, 1e-9) << "t=" << q;
        EXPECT_NEAR(a.y_m, b.y_m, 1e-9) << "t=" << q;
        EXPECT_NEAR(a.yaw_rad, b.yaw_rad, 1e-9) << "t=" << q;
        EXPECT_NEAR(world.robot_progress_s(q), q, 1e-9);
        EXPECT_EQ(world.robot_speed_scale(q), 1.0);
        EXPECT_EQ(world.robot_twist(q).vx_mps, twist.vx_mps);
      }
    }
    EXPECT_NEAR(world.robot_pose(0.031).x_m, ahead.x_m, 1e-12);
  }
}

// A stop command at speed v: the robot goes on at v for the reaction time T, then brakes at a,
// so it stops after exactly v T + v^2 / (2 a) (ISO/TS 15066's stopping distance), and holds.
TEST(SimWorldClosedLoop, StopBrakesWithinTheStoppingDistanceAndHolds) {
  constexpr double kV = 0.5;
  constexpr double kReaction = 0.05;
  constexpr double kDecel = 1.0;
  const RobotMotion motion{Pose2D{-3.0, 0.0, 0.0}, Twist2D{kV, 0.0, 0.0}};
  SimWorld world(motion, {}, {});
  world.enable_closed_loop(RobotBrakingParams{kReaction, kDecel});
  world.advance_robot(2.0, 1.0);
  const double x_command = world.robot_pose(2.0).x_m;
  EXPECT_NEAR(x_command, -2.0, 1e-12);
  for (int k = 1; k <= 60; ++k) world.advance_robot(0.05, 0.0);
  ASSERT_NEAR(world.robot_time_s(), 5.0, 1e-9);
  const double stopping = kV * kReaction + kV * kV / (2.0 * kDecel);  // 0.15 m
  const double x_stop = world.robot_pose(5.0).x_m;
  EXPECT_LE(x_stop - x_command, stopping + 1e-9);
  EXPECT_GE(x_stop - x_command, stopping - 1e-9);  // and the brakes are no better than a
  // Full speed during the reaction time, half speed half-way through braking, stopped after
  // T + v / a = 0.55 s, and held there.
  EXPECT_EQ(world.robot_speed_scale(2.04), 1.0);
  EXPECT_NEAR(world.robot_speed_scale(2.05 + 0.25), 0.5, 1e-9);
  EXPECT_NEAR(world.robot_twist(2.3).vx_mps, 0.25, 1e-9);
  for (const double t : {2.56, 3.0, 4.0, 5.0}) {
    EXPECT_EQ(world.robot_speed_scale(t), 0.0) << "t=" << t;
    EXPECT_NEAR(world.robot_pose(t).x_m, x_stop, 1e-12) << "t=" << t;
    EXPECT_EQ(world.robot_twist(t).vx_mps, 0.0);
  }
  // Extrapolated beyond the advanced time with the stop in force: still there.
  EXPECT_NEAR(world.robot_pose(9.0).x_m, x_stop, 1e-12);
  EXPECT_NEAR(world.robot_progress_s(5.0), 2.0 + (x_stop - x_command) / kV, 1e-9);
}

// SLOW: the robot brakes to the scaled speed and drives on at it; RUN again resumes full speed
// at once (after the reaction time). Without a braking limit a stop is immediate.
TEST(SimWorldClosedLoop, SlowThenRunAndInstantBrakes) {
  const RobotMotion motion{Pose2D{}, Twist2D{0.5, 0.0, 0.0}};
  SimWorld world(motion, {}, {});
  world.enable_closed_loop(RobotBrakingParams{0.1, 1.0});
  world.advance_robot(1.0, 0.4);  // at 1.1 s the scale starts to fall, 0.6 takes 0.3 s
  EXPECT_NEAR(world.robot_speed_scale(1.0), 0.4, 1e-12);
  EXPECT_NEAR(world.robot_speed_scale(0.1 + 0.15), 0.7, 1e-12);
  world.advance_robot(1.0, 0.4);
  EXPECT_NEAR(world.robot_twist(2.0).vx_mps, 0.2, 1e-12);
  const double p = world.robot_progress_s(2.0);
  world.advance_robot(1.0, 1.0);
  EXPECT_NEAR(world.robot_progress_s(3.0), p + 0.1 * 0.4 + 0.9, 1e-9);
  EXPECT_EQ(world.robot_speed_scale(2.2), 1.0);

  SimWorld instant(motion, {}, {});
  instant.enable_closed_loop(RobotBrakingParams{});
  instant.advance_robot(1.0, 1.0);
  instant.advance_robot(1.0, 0.0);
  EXPECT_NEAR(instant.robot_pose(2.0).x_m, 0.5, 1e-12);
  EXPECT_NEAR(instant.robot_pose(1.0).x_m, 0.5, 1e-12);
}

// Open loop (the default) ignores advance_robot: the robot stays a pure function of time.
TEST(SimWorldClosedLoop, OpenLoopIgnoresAdvance) {
  const RobotMotion motion{Pose2D{}, Twist2D{0.5, 0.0, 0.0}};
  SimWorld world(motion, {}, {});
  world.advance_robot(1.0, 0.0);
  EXPECT_EQ(world.robot_time_s(), 0.0);
  EXPECT_EQ(world.robot_pose(4.0).x_m, 2.0);
  EXPECT_EQ(world.robot_progress_s(4.0), 4.0);
  EXPECT_EQ(world.robot_speed_scale(4.0), 1.0);
}

// The lidar scans from the closed-loop pose: a robot stopped at once at its start sees what a
// standing robot there sees, not what the scripted robot 1.5 m further on would.
TEST(SimWorldClosedLoop, LidarScansFromTheClosedLoopPose) {
  Shape post;
  post.kind = Shape::Kind::kCircle;
  post.cx_m = 4.0;
  post.cy_m = 0.5;
  post.radius_m = 0.3;
  post.z_max_m = 1.0;
  const std::vector<StaticObject> statics{StaticObject{7, "post", {post}}};
  SimWorld stopped(RobotMotion{Pose2D{}, Twist2D{0.5, 0.0, 0.0}}, statics, {});
  stopped.enable_closed_loop(RobotBrakingParams{});
  stopped.advance_robot(3.0, 0.0);
  SimWorld standing(RobotMotion{}, statics, {});
  SimLidarParams params;
  params.range_noise_m = 0.0;
  params.beams = 271;
  SimLidar a(stopped, LidarMount{}, params, 0, 1);
  SimLidar b(standing, LidarMount{}, params, 0, 1);
  std::vector<ObstaclePoint> pa(400);
  std::vector<ObstaclePoint> pb(400);
  bool truncated = false;
  const std::size_t na = a.scan(3.0, pa, &truncated);
  const std::size_t nb = b.scan(3.0, pb, &truncated);
  ASSERT_GT(na, 3U);
  ASSERT_EQ(na, nb);
  for (std::size_t i = 0; i < na; ++i) {
    EXPECT_FLOAT_EQ(pa[i].x_m, pb[i].x_m);
    EXPECT_FLOAT_EQ(pa[i].y_m, pb[i].y_m);
  }
}

}  // namespace
}  // namespace safetrack::sim
