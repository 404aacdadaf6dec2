// Settings that make the safety output unsafe on a robot (issue 11, item 9): each is refused at
// load time with its key and line, unless safety.unsafe_for_robot_use: true, which is then stated
// among the assumptions (every health sample carries them).
#include <gtest/gtest.h>

#include <algorithm>
#include <string>
#include <vector>

#include "safetrack/daemon/config.hpp"

namespace safetrack::daemon {
namespace {

constexpr const char* kSim = R"(sensors:
  - name: front
    type: sim_lidar
simulation: {}
)";

Expected<Config, ConfigErrors> load(const std::string& yaml) {
  return load_config_from_string(yaml, "/tmp", "test.yaml");
}

std::string dump(const ConfigErrors& errors) {
  std::string out;
  for (const ConfigError& e : errors) out += "  " + e.to_string() + "\n";
  return out;
}

struct Case {
  const char* yaml;  ///< appended to kSim
  const char* path;  ///< the key the error names
  int line;          ///< its line in the file (kSim has 4)
};

// Each unsafe setting, alone, is refused with its key, its line and a reason.
TEST(ConfigUnsafe, EachUnsafeSettingIsRefusedWithKeyAndLine) {
  const std::vector<Case> cases{
      {"safety:\n  decision:\n    fail_safe_command: run\n", "safety.decision.fail_safe_command",
       7},
      {"safety:\n  decision:\n    human_speed_floor_mps: 0\n",
       "safety.decision.human_speed_floor_mps", 7},
      {"safety:\n  decision:\n    human_speed_floor_mps: 1.5\n",
       "safety.decision.human_speed_floor_mps", 7},
      {"safety:\n  decision:\n    reaction_time_s: 0\n", "safety.decision.reaction_time_s", 7},
      {"safety:\n  decision:\n    robot_reaction_time_s: 0\n",
       "safety.decision.robot_reaction_time_s", 7},
      {"safety:\n  decision:\n    intrusion_distance_m: 0\n",
       "safety.decision.intrusion_distance_m", 7},
      // Below ISO 13855's C for the lidar plane: the sim lidars' C is over 1 m.
      {"safety:\n  decision:\n    intrusion_distance_m: 0.5\n",
       "safety.decision.intrusion_distance_m", 7},
      {"safety:\n  decision:\n    fail_safe_command: slow\n    fail_safe_speed_scale: 1\n",
       "safety.decision.fail_safe_speed_scale", 8},
      {"safety:\n  decision:\n    assume_stationary: true\n", "safety.decision.assume_stationary",
       7},
      {"inputs:\n  odometry:\n    enabled: false\n", "inputs.odometry.enabled", 7},
      {"fault_injection:\n  fusion_stall_after_s: 3\n", "fault_injection.fusion_stall_after_s", 6},
      {"fault_injection:\n  odometry_jump_after_s: 2\n", "fault_injection.odometry_jump_after_s",
       6},
      {"fault_injection:\n  silence_sensor_after_s: 1\n", "fault_injection.silence_sensor_after_s",
       6},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.yaml);
    const auto r = load(std::string(kSim) + c.yaml);
    ASSERT_FALSE(r.has_value()) << "accepted";
    ASSERT_EQ(r.error().size(), 1U) << dump(r.error());
    const ConfigError& e = r.error()[0];
    EXPECT_EQ(e.kind, ConfigErrorKind::kUnsafe);
    EXPECT_EQ(e.path, c.path);
    EXPECT_EQ(e.mark.line, c.line) << e.to_string();
    EXPECT_NE(e.message.find("refused on a robot"), std::string::npos) << e.message;
    EXPECT_NE(e.to_string().find("test.yaml:"), std::string::npos) << e.to_string();
  }
}

// A silenced sensor is both fault injection keys at once.
TEST(ConfigUnsafe, SilencedSensorIsRefused) {
  const auto r = load(std::string(kSim) +
                      "fault_injection: {silence_sensor: front, silence_sensor_after_s: 1}\n");
  ASSERT_FALSE(r.has_value());
  ASSERT_EQ(r.error().size(), 2U) << dump(r.error());
  EXPECT_EQ(r.error()[0].path, "fault_injection.silence_sensor");
  EXPECT_EQ(r.error()[1].path, "fault_injection.silence_sensor_after_s");
}

// The values that are safe load: the ISO speed, the default C (not given), a fixed base without
// odometry, fault injection keys at their no-op values (the reference config lists them so).
TEST(ConfigUnsafe, SafeValuesLoad) {
  const auto r = load(std::string(kSim) +
                      "robot: {mobile: false}\n"
                      "inputs: {odometry: {enabled: false}}\n"
                      "safety: {decision: {human_speed_floor_mps: 1.6, fail_safe_command: slow}}\n"
                      "fault_injection: {fusion_stall_after_s: 0, silence_sensor: \"\"}\n");
  ASSERT_TRUE(r.has_value()) << dump(r.error());
  EXPECT_TRUE(unsafe_settings(*r).empty());
  const std::vector<std::string> a = assumptions(*r);
  EXPECT_TRUE(std::none_of(a.begin(), a.end(), [](const std::string& s) {
    return s.find(kUnsafeForRobotUse) != std::string::npos;
  }));
}

// Every refusal is reported at once, each with its key.
TEST(ConfigUnsafe, AllRefusalsAtOnce) {
  const auto r = load(std::string(kSim) +
                      "inputs: {odometry: {enabled: false}}\n"
                      "safety: {decision: {fail_safe_command: run, reaction_time_s: 0}}\n");
  ASSERT_FALSE(r.has_value());
  ASSERT_EQ(r.error().size(), 3U) << dump(r.error());
  for (const ConfigError& e : r.error()) EXPECT_EQ(e.kind, ConfigErrorKind::kUnsafe);
}

// With unsafe_for_robot_use the same settings load, and the first assumption (which every
// health sample carries) names each of them.
TEST(ConfigUnsafe, ExplicitUnsafeAcceptsAndStatesIt) {
  const auto r = load(std::string(kSim) +
                      "inputs: {odometry: {enabled: false}}\n"
                      "safety: {unsafe_for_robot_use: true, decision: {fail_safe_command: run}}\n"
                      "fault_injection: {fusion_stall_after_s: 3}\n");
  ASSERT_TRUE(r.has_value()) << dump(r.error());
  EXPECT_TRUE(r->safety.unsafe_for_robot_use);
  const std::vector<std::string> a = assumptions(*r);
  ASSERT_FALSE(a.empty());
  EXPECT_EQ(a[0], std::string(kUnsafeForRobotUse) +
                      ": safety.decision.fail_safe_command, inputs.odometry.enabled, "
                      "fault_injection.fusion_stall_after_s");
  EXPECT_LE(a[0].size(), 160U) << "a health text holds 160 characters";
  EXPECT_TRUE(std::any_of(a.begin(), a.end(), [](const std::string& s) {
    return s.rfind("safety.decision.fail_safe_command: run:", 0) == 0;
  }));
}

// unsafe_for_robot_use alone is still stated (the operator asked for it).
TEST(ConfigUnsafe, ExplicitUnsafeWithoutUnsafeSettingIsStated) {
  const auto r = load(std::string(kSim) + "safety: {unsafe_for_robot_use: true}\n");
  ASSERT_TRUE(r.has_value()) << dump(r.error());
  const std::vector<std::string> a = assumptions(*r);
  ASSERT_FALSE(a.empty());
  EXPECT_EQ(a[0], std::string(kUnsafeForRobotUse) + ": no refused setting in use");
}

// A hand-built config (no reader) is judged on its values: C = 0 counts as given.
TEST(ConfigUnsafe, HandBuiltConfigIsChecked) {
  Config c;
  c.sensors.resize(1);
  c.sensors[0].name = "front";
  c.simulation = SimulationConfig{};
  c.safety.decision.intrusion_distance_m = 0.0;
  const ConfigErrors errors = check_consistency(c);
  ASSERT_EQ(errors.size(), 1U) << dump(errors);
  EXPECT_EQ(errors[0].path, "safety.decision.intrusion_distance_m");
  c.safety.unsafe_for_robot_use = true;
  EXPECT_TRUE(check_consistency(c).empty());
}

}  // namespace
}  // namespace safetrack::daemon
