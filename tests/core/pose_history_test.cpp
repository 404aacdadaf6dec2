// PoseHistory: the odometry pose at any stamp, by interpolation between samples and bounded
// extrapolation beyond the newest.
#include "safetrack/core/pose_history.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>

namespace safetrack {
namespace {

constexpr MonoTimeNs kMs = 1'000'000;

TEST(PoseHistory, EmptyHasNoPose) {
  const PoseHistory h(4);
  EXPECT_FALSE(h.pose_at(0).has_value());
  EXPECT_TRUE(h.empty());
}

TEST(PoseHistory, InterpolatesBetweenSamples) {
  PoseHistory h(8);
  ASSERT_TRUE(h.push(100 * kMs, {1.0, 2.0, 0.0}));
  ASSERT_TRUE(h.push(200 * kMs, {2.0, 4.0, 0.2}));
  ASSERT_TRUE(h.push(300 * kMs, {2.0, 6.0, 0.2}));
  const Pose2D p = h.pose_at(125 * kMs).value();
  EXPECT_NEAR(p.x_m, 1.25, 1e-12);
  EXPECT_NEAR(p.y_m, 2.5, 1e-12);
  EXPECT_NEAR(p.yaw_rad, 0.05, 1e-12);
  const Pose2D q = h.pose_at(250 * kMs).value();
  EXPECT_NEAR(q.x_m, 2.0, 1e-12);
  EXPECT_NEAR(q.y_m, 5.0, 1e-12);
  // At a sample: that sample.
  EXPECT_NEAR(h.pose_at(200 * kMs)->y_m, 4.0, 1e-12);
}

// Yaw is interpolated the shorter way round, across +-pi.
TEST(PoseHistory, InterpolatesYawAcrossPi) {
  PoseHistory h(4);
  const double pi = std::numbers::pi;
  ASSERT_TRUE(h.push(0, {0.0, 0.0, pi - 0.1}));
  ASSERT_TRUE(h.push(100 * kMs, {0.0, 0.0, -pi + 0.1}));
  const double yaw = h.pose_at(50 * kMs)->yaw_rad;
  EXPECT_NEAR(std::abs(yaw), pi, 1e-9);
}

// Beyond the newest sample the last velocity carries on, for at most max_extrapolation_s; before
// the oldest the oldest is held.
TEST(PoseHistory, ExtrapolatesBoundedAndHoldsBeforeTheOldest) {
  PoseHistory h(4, 0.1);
  ASSERT_TRUE(h.push(0, {0.0, 0.0, 0.0}));
  ASSERT_TRUE(h.push(100 * kMs, {1.0, 0.0, 0.1}));  // 10 m/s, 1 rad/s
  EXPECT_NEAR(h.pose_at(150 * kMs)->x_m, 1.5, 1e-12);
  EXPECT_NEAR(h.pose_at(150 * kMs)->yaw_rad, 0.15, 1e-12);
  EXPECT_NEAR(h.pose_at(200 * kMs)->x_m, 2.0, 1e-12);
  EXPECT_NEAR(h.pose_at(900 * kMs)->x_m, 2.0, 1e-12) << "held after 0.1 s";
  EXPECT_NEAR(h.pose_at(-50 * kMs)->x_m, 0.0, 1e-12);
  // One sample: held everywhere.
  PoseHistory one(4);
  ASSERT_TRUE(one.push(10, {3.0, 0.0, 0.0}));
  EXPECT_NEAR(one.pose_at(1'000 * kMs)->x_m, 3.0, 1e-12);
}

// A stamp that does not advance, or a non-finite pose, is refused and counted; a full history
// forgets its oldest sample.
TEST(PoseHistory, RefusesOldStampsAndNonFinitePosesAndForgetsTheOldest) {
  PoseHistory h(3);
  ASSERT_TRUE(h.push(100, {1.0, 0.0, 0.0}));
  EXPECT_FALSE(h.push(100, {2.0, 0.0, 0.0}));
  EXPECT_FALSE(h.push(50, {2.0, 0.0, 0.0}));
  EXPECT_FALSE(h.push(200, {std::numeric_limits<double>::quiet_NaN(), 0.0, 0.0}));
  EXPECT_EQ(h.refused(), 3U);
  EXPECT_EQ(h.size(), 1U);
  ASSERT_TRUE(h.push(200, {2.0, 0.0, 0.0}));
  ASSERT_TRUE(h.push(300, {3.0, 0.0, 0.0}));
  ASSERT_TRUE(h.push(400, {4.0, 0.0, 0.0}));
  EXPECT_EQ(h.size(), 3U);
  EXPECT_NEAR(h.pose_at(100)->x_m, 2.0, 1e-12) << "the sample at 100 is forgotten";
  EXPECT_NEAR(h.pose_at(350)->x_m, 3.5, 1e-12);
  EXPECT_EQ(h.newest().stamp_ns, 400);
  h.clear();
  EXPECT_TRUE(h.empty());
}

}  // namespace
}  // namespace safetrack
