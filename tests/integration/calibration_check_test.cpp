// The run-time calibration check in the real daemon: safetrack-fakenect-record renders the demo
// robot (config/robot/demo_manipulator.urdf, the robot of config/sim-depth.yaml) and the
// simulator's walk_around scenario (a person walking round the robot) from a camera behind the
// robot looking over its arm, with the camera's true mount; a real safetrackd replays it through
// the driver's pump, once configured with that true mount and once with a mount 2 cm and 2 deg
// off, and a real safetrack-echo reads the safety command and health over DDS on loopback.
// Checked: the wrong mount raises invalid_calibration (reason calibration_invalid, the camera named
// in health); the true mount never does, while the check judged its frames all along (the
// daemon's final log line: frames judged, raised 0 times), so the check could have fired.
// No timing thresholds: the times are reported by the test output, not asserted.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "child_process.hpp"

namespace safetrack {
namespace {

using namespace std::chrono_literals;
using test::ChildProcess;

int unique_domain(int test_index) {
  return 100 + (getpid() * 13 + 70 + test_index) % 120;
}

/// The camera's true mount: behind the robot, 1.3 m up, looking forward, 30 deg down.
struct Mount {
  double x_m{-0.7};
  double y_m{0.0};
  double z_m{1.3};
  double yaw_deg{0.0};
  double pitch_deg{30.0};
};

/// The final log line of the calibration check, parsed.
struct CheckSummary {
  bool found{false};
  long judged{0};
  long over{0};
  long raised{0};
  double max_fraction{0.0};
};

CheckSummary parse_summary(const std::string& log, const std::string& camera) {
  CheckSummary s;
  const std::string key = "final: sensor '" + camera + "': calibration check: ";
  const auto at = log.find(key);
  if (at == std::string::npos) return s;
  const std::string rest = log.substr(at + key.size());
  s.found = std::sscanf(rest.c_str(),
                        "%ld frames judged, %ld over the bound, largest misfit fraction of the "
                        "robot pixels in view %lf, raised invalid_calibration %ld",
                        &s.judged, &s.over, &s.max_fraction, &s.raised) == 4;
  return s;
}

struct CalibrationCheckFixture : ::testing::Test {
  CalibrationCheckFixture() : dir(test::make_temp_dir("safetrack-calibcheck-it")) {}
  ~CalibrationCheckFixture() override { std::filesystem::remove_all(dir); }

  std::filesystem::path write_config(const std::string& name, const std::string& robot, int domain,
                                     const Mount& m) const {
    const auto path = dir / name;
    std::ofstream(path) << "robot_id: " << robot << "\n"
                        << "urdf: \"" << SAFETRACK_DEMO_URDF << "\"\n"
                        << "dds: {domain_id: " << domain << "}\n"
                        << "realtime: {lock_memory: false}\n"
                        << "fusion: {rate_hz: 20, watchdog_stall_ms: 300}\n"
                        << "sensors:\n"
                        << "  - name: arm_cam\n    type: kinect\n    rate_hz: 10\n"
                        << "    deadline_ms: 500\n"
                        << "    mount: {x_m: " << m.x_m << ", y_m: " << m.y_m << ", z_m: " << m.z_m
                        << ", yaw_deg: " << m.yaw_deg << "}\n"
                        << "    kinect:\n      pitch_deg: " << m.pitch_deg << "\n"
                        << "      replay_path: \"" << (dir / "replay").string() << "\"\n"
                        << "      pump: \"" << KINECT_PUMP_PATH << "\"\n"
                        << "robot: {mobile: false}\n"
                        << "inputs: {odometry: {enabled: false}}\n"
                        << "simulation: {scenario: walk_around, seed: 1, duration_s: 0}\n";
    return path;
  }

  /// 10 s of frames at 10 Hz from the true mount (the pump loops the recording).
  void record() {
    const auto cfg = write_config("record.yaml", "rec", 0, Mount{});
    ChildProcess rec(FAKENECT_RECORD_PATH, {"--config", cfg.string(), "--seconds", "10"}, {}, dir,
                     "record");
    const auto code = rec.wait_for_exit(120s);
    ASSERT_TRUE(code.has_value()) << "safetrack-fakenect-record did not finish";
    ASSERT_EQ(*code, 0) << rec.stderr_text();
  }

  std::map<std::string, std::string> env() const {
    return {{"CYCLONEDDS_URI", std::string("file://") + CYCLONEDDS_LOOPBACK_CONFIG}};
  }

  struct Run {
    std::vector<nlohmann::json> commands;
    std::vector<nlohmann::json> health;
    std::string daemon_log;
    CheckSummary summary;
  };

  /// Runs the daemon with `mount` while reading `commands` safety commands (20 Hz) and the
  /// health samples meanwhile.
  Run run(const std::string& robot, int domain, const Mount& mount, int commands) {
    Run r;
    const auto cfg = write_config(robot + ".yaml", robot, domain, mount);
    ChildProcess daemon(SAFETRACKD_PATH, {"--config", cfg.string()}, env(), dir,
                        "safetrackd-" + robot);
    const std::string timeout = std::to_string(commands / 20 + 40);
    ChildProcess cmd(SAFETRACK_ECHO_PATH,
                     {"--topic", "safety", "--robot-id", robot, "--domain", std::to_string(domain),
                      "--count", std::to_string(commands), "--timeout-s", timeout},
                     env(), dir, "echo-cmd-" + robot);
    ChildProcess health(SAFETRACK_ECHO_PATH,
                        {"--topic", "health", "--robot-id", robot, "--domain",
                         std::to_string(domain), "--count", "100000", "--timeout-s", timeout},
                        env(), dir, "echo-health-" + robot);
    EXPECT_TRUE(cmd.wait_for_exit(std::chrono::seconds(commands / 20 + 60)).has_value());
    health.send_signal(SIGTERM);
    (void)health.wait_for_exit(10s);
    daemon.send_signal(SIGTERM);
    const auto daemon_exit = daemon.wait_for_exit(15s);
    EXPECT_TRUE(daemon_exit.has_value()) << "safetrackd did not stop";
    EXPECT_EQ(daemon_exit.value_or(-1), 0) << daemon.stderr_text();
    const auto lines = [](const std::string& text) {
      std::vector<nlohmann::json> out;
      std::istringstream in(text);
      for (std::string line; std::getline(in, line);) {
        if (!line.empty()) out.push_back(nlohmann::json::parse(line));
      }
      return out;
    };
    r.commands = lines(cmd.stdout_text());
    r.health = lines(health.stdout_text());
    r.daemon_log = daemon.stderr_text() + daemon.stdout_text();
    r.summary = parse_summary(r.daemon_log, "arm_cam");
    return r;
  }

  std::filesystem::path dir;
};

/// Index of the first command whose reason is calibration_invalid, or -1.
int first_invalid(const std::vector<nlohmann::json>& commands) {
  for (std::size_t i = 0; i < commands.size(); ++i) {
    if (commands[i].at("reason") == "calibration_invalid") return static_cast<int>(i);
  }
  return -1;
}

/// Seconds from the first command not decided at start-up to `to` (by their stamps).
double seconds_from_first_data(const std::vector<nlohmann::json>& commands, int to) {
  for (int i = 0; i <= to; ++i) {
    if (commands[static_cast<std::size_t>(i)].at("reason") != "startup") {
      return 1e-9 * static_cast<double>(
                        commands[static_cast<std::size_t>(to)].at("stamp_ns").get<std::int64_t>() -
                        commands[static_cast<std::size_t>(i)].at("stamp_ns").get<std::int64_t>());
    }
  }
  return -1.0;
}

TEST_F(CalibrationCheckFixture, WrongMountRaisesInvalidCalibrationTrueMountNever) {
  ASSERT_NO_FATAL_FAILURE(record());

  // 2 cm to the side and 2 deg of heading off: the self-filter's robot is not where the robot is.
  Mount wrong;
  wrong.y_m += 0.02;
  wrong.yaw_deg += 2.0;
  const std::string bad_robot = "it_calib_wrong_" + std::to_string(getpid());
  const Run bad = run(bad_robot, unique_domain(1), wrong, 200);
  ASSERT_EQ(bad.commands.size(), 200U) << bad.daemon_log;
  const int raised_at = first_invalid(bad.commands);
  ASSERT_GE(raised_at, 0) << "invalid_calibration never raised with the wrong mount; "
                          << bad.daemon_log;
  std::printf(
      "[ measured ] wrong mount: calibration_invalid %.2f s after the first command "
      "decided on data (command %d of %zu)\n",
      seconds_from_first_data(bad.commands, raised_at), raised_at, bad.commands.size());
  EXPECT_EQ(bad.commands.back().at("command"), "protective_stop") << bad.commands.back().dump();
  bool named = false;
  for (const auto& h : bad.health) {
    named = named || h.at("messages").dump().find("invalid calibration: camera 'arm_cam'") !=
                         std::string::npos;
  }
  EXPECT_TRUE(named) << "no health message names the camera's invalid calibration";
  ASSERT_TRUE(bad.summary.found) << bad.daemon_log;
  EXPECT_GE(bad.summary.raised, 1);
  std::printf(
      "[ measured ] wrong mount: %ld frames judged, %ld over, largest misfit fraction %.4f\n",
      bad.summary.judged, bad.summary.over, bad.summary.max_fraction);

  const std::string good_robot = "it_calib_true_" + std::to_string(getpid());
  const Run good = run(good_robot, unique_domain(2), Mount{}, 400);
  ASSERT_EQ(good.commands.size(), 400U) << good.daemon_log;
  EXPECT_EQ(first_invalid(good.commands), -1)
      << "the true mount raised invalid_calibration: "
      << good.commands[static_cast<std::size_t>(std::max(0, first_invalid(good.commands)))].dump();
  ASSERT_TRUE(good.summary.found) << good.daemon_log;
  // The check was live: it judged (nearly) every frame of the ~20 s and never raised.
  EXPECT_GT(good.summary.judged, 100) << good.daemon_log;
  EXPECT_EQ(good.summary.raised, 0);
  std::printf(
      "[ measured ] true mount: %ld frames judged, %ld over, largest misfit fraction %.4f\n",
      good.summary.judged, good.summary.over, good.summary.max_fraction);
}

}  // namespace
}  // namespace safetrack
