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
