// The default intrusion distance C follows ISO 13855 from the lidars' mounting heights (issue 11,
// item 7); an explicit safety.decision.intrusion_distance_m wins.
#include <gtest/gtest.h>

#include <string>

#include "safetrack/daemon/config.hpp"

namespace safetrack::daemon {
namespace {

Config load(const std::string& yaml) {
  auto r = load_config_from_string(yaml, "/tmp", "test.yaml");
  EXPECT_TRUE(r.has_value());
  return r ? *r : Config{};
}

std::string lidars(double z_front, double z_rear, const std::string& extra = {}) {
  return "sensors:\n"
         "  - name: front\n    type: sim_lidar\n    mount: {z_m: " +
         std::to_string(z_front) +
         "}\n"
         "  - name: rear\n    type: sim_lidar\n    mount: {z_m: " +
         std::to_string(z_rear) + "}\nsimulation: {}\n" + extra;
}

// Before: C was 0.1 m whatever the sensors. 1.2 m - 0.4 * 0.2 m = 1.12 m for the lowest plane.
TEST(IntrusionDistance, DefaultFollowsIso13855ForTheLowestLidar) {
  const Config c = load(lidars(0.5, 0.2));
  EXPECT_NEAR(c.safety.decision.intrusion_distance_m, 1.12, 1e-12);
  EXPECT_NEAR(standard_intrusion_distance(c), 1.12, 1e-12);
  // High planes get the standard's minimum, 0.85 m, from H = 0.875 m on.
  EXPECT_NEAR(load(lidars(0.9, 1.5)).safety.decision.intrusion_distance_m, 0.85, 1e-12);
}

// The detection delay in T_r is the slowest sensor's scan period (issue 12): the 15 Hz lidar's
// 66.7 ms, not the 40 Hz one's 25 ms.
TEST(DetectionTime, IsTheLongestSensorPeriod) {
  const Config two = load(
      "sensors:\n"
      "  - name: front\n    type: sim_lidar\n    rate_hz: 40\n"
      "  - name: rear\n    type: sim_lidar\n    rate_hz: 15\nsimulation: {}\n");
  EXPECT_NEAR(two.safety.decision.detection_time_s, 1.0 / 15.0, 1e-12);
  EXPECT_NEAR(sensor_detection_time(two), 1.0 / 15.0, 1e-12);
  const Config fast = load(
      "sensors:\n"
      "  - name: front\n    type: sim_lidar\n    rate_hz: 40\nsimulation: {}\n");
  EXPECT_NEAR(fast.safety.decision.detection_time_s, 0.025, 1e-12);
}

TEST(IntrusionDistance, AnExplicitValueAtOrAboveTheStandardWins) {
  const Config c = load(lidars(0.2, 0.2, "safety:\n  decision:\n    intrusion_distance_m: 1.5\n"));
  EXPECT_DOUBLE_EQ(c.safety.decision.intrusion_distance_m, 1.5);
}

// Below the standard is an unsafe setting: refused with the key and the standard's value, unless
// safety.unsafe_for_robot_use says otherwise.
TEST(IntrusionDistance, AnExplicitValueBelowTheStandardIsRefused) {
  const auto refused = load_config_from_string(
      lidars(0.2, 0.2, "safety:\n  decision:\n    intrusion_distance_m: 0.3\n"), "/tmp",
      "test.yaml");
  ASSERT_FALSE(refused.has_value());
  ASSERT_FALSE(refused.error().empty());
  EXPECT_EQ(refused.error()[0].path, "safety.decision.intrusion_distance_m");
  EXPECT_NE(refused.error()[0].message.find("1.12 m"), std::string::npos)
      << refused.error()[0].message;
  const Config c = load(lidars(
      0.2, 0.2,
      "safety:\n  unsafe_for_robot_use: true\n  decision:\n    intrusion_distance_m: 0.3\n"));
  EXPECT_DOUBLE_EQ(c.safety.decision.intrusion_distance_m, 0.3);
}

}  // namespace
}  // namespace safetrack::daemon
