// LidarPreprocessor: each removal reason on its own, the order of reasons, the mount transform,
// a full slot, and no allocation in run().
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <vector>

#include "alloc_counter.hpp"
#include "safetrack/drivers/lidar_scan.hpp"

namespace safetrack::drivers {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

LidarPreprocessParams no_filters() {
  LidarPreprocessParams p;
  p.min_range_m = 0.05;
  p.max_range_m = 30.0;
  p.shadow_angle_deg = 0.0;
  p.footprint_padding_m = 0.0;
  return p;
}

LidarScan scan_of(const std::vector<float>& r, double angle_min_deg, double inc_deg) {
  LidarScan s;
  s.stamp_ns = 7;
  s.angle_min_rad = angle_min_deg * kDeg;
  s.angle_increment_rad = inc_deg * kDeg;
  s.ranges_m = r;
  return s;
}

// NaN, +inf, 0 and negative ranges are "invalid" (no return); too short and too long ones are
// "out_of_range": counted apart.
TEST(LidarPreprocess, InvalidAndOutOfRange) {
  const std::vector<float> r{kNaN, kInf, 0.0F, -1.0F, 0.01F, 31.0F, 1.0F};
  const LidarPreprocessor pre(no_filters(), SensorMount{});
  std::vector<ObstaclePoint> out(10);
  PreprocessCounters c;
  EXPECT_EQ(pre.run(scan_of(r, 0.0, 1.0), out, c), 1U);
  EXPECT_EQ(c.invalid, 4U);
  EXPECT_EQ(c.out_of_range, 2U);
  EXPECT_EQ(c.kept, 1U);
}

// Identity mount: a ray at +90 deg of 2 m lands at (0, 2, z).
TEST(LidarPreprocess, IdentityGeometry) {
  const std::vector<float> r{1.0F, 2.0F, 3.0F};
  const LidarPreprocessor pre(no_filters(), SensorMount{0.0, 0.0, 0.25, 0.0});
  std::vector<ObstaclePoint> out(3);
  PreprocessCounters c;
  ASSERT_EQ(pre.run(scan_of(r, 0.0, 90.0), out, c), 3U);
  EXPECT_NEAR(out[0].x_m, 1.0, 1e-6);
  EXPECT_NEAR(out[0].y_m, 0.0, 1e-6);
  EXPECT_NEAR(out[1].x_m, 0.0, 1e-6);
  EXPECT_NEAR(out[1].y_m, 2.0, 1e-6);
  EXPECT_NEAR(out[2].x_m, -3.0, 1e-6);
  EXPECT_FLOAT_EQ(out[2].z_m, 0.25F);
}

// Mount transform: sensor at (0.5, -0.2) looking left (yaw +90 deg): its forward ray of 1 m
// ends at (0.5, 0.8) in the base frame; its -90 deg ray at (1.5, -0.2).
TEST(LidarPreprocess, MountTransform) {
  const std::vector<float> r{1.0F, 1.0F};
  const LidarPreprocessor pre(no_filters(), SensorMount{0.5, -0.2, 0.3, 90.0 * kDeg});
  std::vector<ObstaclePoint> out(2);
  PreprocessCounters c;
  ASSERT_EQ(pre.run(scan_of(r, 0.0, -90.0), out, c), 2U);
  EXPECT_NEAR(out[0].x_m, 0.5, 1e-6);
  EXPECT_NEAR(out[0].y_m, 0.8, 1e-6);
  EXPECT_NEAR(out[1].x_m, 1.5, 1e-6);
  EXPECT_NEAR(out[1].y_m, -0.2, 1e-6);
  EXPECT_FLOAT_EQ(out[1].z_m, 0.3F);
}

// A long scan keeps its geometry exactly (the rotation recurrence is re-seeded): 1141 beams of
// an LMS5xx over 190 deg, each point at its own angle within 1e-5 m.
TEST(LidarPreprocess, LongScanGeometry) {
  const int n = 1141;
  std::vector<float> r(n, 10.0F);
  const LidarPreprocessor pre(no_filters(), SensorMount{0.1, 0.2, 0.0, 0.3});
  std::vector<ObstaclePoint> out(n);
  PreprocessCounters c;
  ASSERT_EQ(pre.run(scan_of(r, -95.0, 190.0 / (n - 1)), out, c), static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    const double a = -95.0 * kDeg + i * (190.0 / (n - 1)) * kDeg + 0.3;
    ASSERT_NEAR(out[i].x_m, 0.1 + 10.0 * std::cos(a), 2e-5) << i;
    ASSERT_NEAR(out[i].y_m, 0.2 + 10.0 * std::sin(a), 2e-5) << i;
  }
}

// Angular masks in the sensor frame, also across +-180 deg (170..190 removes the rear).
TEST(LidarPreprocess, AngularMasks) {
  std::vector<float> r(36, 5.0F);  // -180, -170, ..., 170 deg
  auto p = no_filters();
  p.masks = {AngleMask{-45.0, -25.0}, AngleMask{170.0, 190.0}};
  const LidarPreprocessor pre(p, SensorMount{});
  std::vector<ObstaclePoint> out(36);
  PreprocessCounters c;
  const std::size_t n = pre.run(scan_of(r, -180.0, 10.0), out, c);
  // -40, -30 removed by the first mask; -180 (= 180) and 170 by the second.
  EXPECT_EQ(c.masked, 4U);
  EXPECT_EQ(n, 32U);
  for (std::size_t i = 0; i < n; ++i) {
    const double a = std::atan2(out[i].y_m, out[i].x_m) / kDeg;
    EXPECT_FALSE(a > -45.5 && a < -24.5) << a;
    EXPECT_FALSE(a > 165.0 || a < -175.0) << a;
  }
}

// Footprint: rays ending inside the robot's polygon (or within the padding of it) are self-hits;
// a point just outside the padding is kept.
TEST(LidarPreprocess, FootprintSelfHits) {
  auto p = no_filters();
  p.footprint = {{0.4, 0.3}, {-0.4, 0.3}, {-0.4, -0.3}, {0.4, -0.3}};
  p.footprint_padding_m = 0.05;
  // Sensor at the robot's centre looking forward: ranges along +x.
  const std::vector<float> r{0.2F, 0.39F, 0.44F, 0.46F, 2.0F};
  const LidarPreprocessor pre(p, SensorMount{0.0, 0.0, 0.2, 0.0});
  std::vector<ObstaclePoint> out(5);
  PreprocessCounters c;
  std::vector<float> rays;
  const std::size_t n = pre.run(scan_of(r, 0.0, 0.0), out, c);
  EXPECT_EQ(c.self_hits, 3U);  // 0.2 and 0.39 inside, 0.44 within the 5 cm padding
  ASSERT_EQ(n, 2U);
  EXPECT_NEAR(out[0].x_m, 0.46, 1e-6);
}

// A concave footprint (an L shape, e.g. a manipulator's base plate): the notch is not the robot.
TEST(LidarPreprocess, ConcaveFootprint) {
  auto p = no_filters();
  p.footprint = {{0, 0}, {1, 0}, {1, 0.2}, {0.2, 0.2}, {0.2, 1}, {0, 1}};
  p.footprint_padding_m = 0.0;
  const LidarPreprocessor pre(p, SensorMount{});
  std::vector<ObstaclePoint> out(4);
  PreprocessCounters c;
  // Rays at 45 deg: 0.1*sqrt2 (inside the corner), 0.5*sqrt2 (in the notch), 1.4 (outside).
  const std::vector<float> r{static_cast<float>(0.1 * std::sqrt(2.0)),
                             static_cast<float>(0.5 * std::sqrt(2.0)), 1.6F};
  EXPECT_EQ(pre.run(scan_of(r, 45.0, 0.0), out, c), 2U);
  EXPECT_EQ(c.self_hits, 1U);
}

// Veiling points: behind a thin foreground object the mixed pixels between it and the wall are
// removed; the foreground edge itself (nearer point of each pair) is always kept.
TEST(LidarPreprocess, ShadowPointsAtDepthEdges) {
  auto p = no_filters();
  p.shadow_angle_deg = 10.0;
  // Wall at 5 m; a 1-beam pole at 1 m; a mixed pixel at 3 m right behind it.
  const std::vector<float> r{5.0F, 5.0F, 5.0F, 1.0F, 3.0F, 5.0F, 5.0F, 5.0F};
  const LidarPreprocessor pre(p, SensorMount{});
  std::vector<ObstaclePoint> out(8);
  PreprocessCounters c;
  const std::size_t n = pre.run(scan_of(r, -2.0, 0.5), out, c);
  // Removed: the mixed pixel (3 m, veiled by the pole), the wall points next to the pole (2: at
  // 5 m beside 1 m) and the wall point next to the mixed pixel (5 m beside 3 m).
  EXPECT_EQ(c.shadows, 3U);
  EXPECT_EQ(n, 5U);
  bool pole_kept = false;
  for (std::size_t i = 0; i < n; ++i)
    pole_kept |= std::abs(std::hypot(out[i].x_m, out[i].y_m) - 1.0) < 1e-4;
  EXPECT_TRUE(pole_kept);
  // A wall seen face-on (neighbours at nearly equal range) loses nothing.
  const std::vector<float> wall(20, 4.0F);
  EXPECT_EQ(pre.run(scan_of(wall, -5.0, 0.5), out, c), 8U);  // slot of 8: the rest dropped_full
  EXPECT_EQ(c.shadows, 0U);
  EXPECT_EQ(c.dropped_full, 12U);
}

// Each ray is counted under the first reason only; the counters add up to the ray count.
TEST(LidarPreprocess, CountersAddUp) {
  auto p = no_filters();
  p.masks = {AngleMask{-1.0, 1.0}};
  p.footprint = {{0.1, 0.1}, {-0.1, 0.1}, {-0.1, -0.1}, {0.1, -0.1}};
  p.shadow_angle_deg = 5.0;
  std::vector<float> r;
  for (int i = 0; i < 360; ++i)
    r.push_back(i % 7 == 0 ? kNaN : (i % 11 == 0 ? 0.08F : 2.0F + (i % 13 == 0 ? 3.0F : 0.0F)));
  const LidarPreprocessor pre(p, SensorMount{});
  std::vector<ObstaclePoint> out(100);
  PreprocessCounters c;
  const std::size_t n = pre.run(scan_of(r, -180.0, 1.0), out, c);
  EXPECT_EQ(n, 100U);
  EXPECT_EQ(
      c.kept + c.invalid + c.out_of_range + c.masked + c.self_hits + c.shadows + c.dropped_full,
      360U);
  EXPECT_GT(c.invalid, 0U);
  EXPECT_GT(c.self_hits, 0U);
  EXPECT_GT(c.masked, 0U);
  EXPECT_GT(c.shadows, 0U);
  EXPECT_GT(c.dropped_full, 0U);
}

// run() allocates nothing.
TEST(LidarPreprocess, RunDoesNotAllocate) {
  auto p = no_filters();
  p.masks = {AngleMask{10.0, 20.0}};
  p.footprint = {{0.3, 0.3}, {-0.3, 0.3}, {-0.3, -0.3}, {0.3, -0.3}};
  p.shadow_angle_deg = 8.0;
  const LidarPreprocessor pre(p, SensorMount{0.1, 0.0, 0.2, 0.1});
  std::vector<float> r(1141, 3.0F);
  std::vector<ObstaclePoint> out(1141);
  PreprocessCounters c;
  test::AllocationCounter counter;
  (void)pre.run(scan_of(r, -95.0, 1.0 / 6.0), out, c);
  EXPECT_EQ(counter.allocations(), 0U);
}

}  // namespace
}  // namespace safetrack::drivers
