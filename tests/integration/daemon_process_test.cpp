// The daemon as a newcomer and systemd see it: a real safetrackd process on the simulated robot,
// read by a real safetrack-echo process over DDS on loopback; systemd played through
// NOTIFY_SOCKET; configuration errors as printed to the terminal.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "child_process.hpp"
#include "fake_systemd.hpp"

namespace safetrack {
namespace {

using namespace std::chrono_literals;
using test::ChildProcess;

std::int64_t now_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return ts.tv_sec * 1'000'000'000LL + ts.tv_nsec;
}

/// A DDS domain of its own per test and process, so parallel tests never hear each other.
int unique_domain(int test_index) {
  return 100 + (getpid() * 7 + test_index) % 120;
}

struct DaemonFixture : ::testing::Test {
  DaemonFixture() : dir(test::make_temp_dir("safetrack-it")) {}
  ~DaemonFixture() override { std::filesystem::remove_all(dir); }

  std::filesystem::path write_config(const std::string& robot_id, int domain,
                                     const std::string& extra = "") {
    const auto path = dir / "config.yaml";
    std::ofstream(path) << "robot_id: " << robot_id << "\n"
                        << "dds: {domain_id: " << domain << "}\n"
                        << "realtime: {lock_memory: false}\n"
                        << "fusion: {rate_hz: 20, watchdog_stall_ms: 300}\n"
                        << "sensors:\n"
                        << "  - name: front_left\n    type: sim_lidar\n    rate_hz: 15\n"
                        << "    mount: {x_m: 0.4, y_m: 0.3, z_m: 0.2, yaw_deg: 45}\n"
                        << "  - name: rear_right\n    type: sim_lidar\n    rate_hz: 15\n"
                        << "    mount: {x_m: -0.4, y_m: -0.3, z_m: 0.2, yaw_deg: -135}\n"
                        << "simulation: {scenario: walk_around, duration_s: 0}\n"
                        << extra;
    return path;
  }

  std::map<std::string, std::string> dds_env() const {
    return {{"CYCLONEDDS_URI", std::string("file://") + CYCLONEDDS_LOOPBACK_CONFIG}};
  }

  static std::vector<nlohmann::json> json_lines(const std::string& text) {
    std::vector<nlohmann::json> out;
    std::istringstream in(text);
    for (std::string line; std::getline(in, line);) {
      if (!line.empty()) out.push_back(nlohmann::json::parse(line));
    }
    return out;
  }

  std::filesystem::path dir;
};

// Tracks published by the daemon arrive in another process, and they describe the simulated
// world: the person walking around the robot on a 2.2 m circle is tracked as moving.
TEST_F(DaemonFixture, TracksCrossProcessBoundaryOverDds) {
  const int domain = unique_domain(1);
  const std::string robot = "it_tracks_" + std::to_string(getpid());
  ChildProcess daemon(SAFETRACKD_PATH, {"--config", write_config(robot, domain).string()},
                      dds_env(), dir, "safetrackd");
  ChildProcess echo(SAFETRACK_ECHO_PATH,
                    {"--topic", "tracks", "--robot-id", robot, "--domain", std::to_string(domain),
                     "--count", "80", "--timeout-s", "30"},
                    dds_env(), dir, "echo");
  const auto echo_exit = echo.wait_for_exit(40s);
  ASSERT_TRUE(echo_exit.has_value()) << "safetrack-echo did not finish";
  EXPECT_EQ(*echo_exit, 0) << echo.stderr_text();
  daemon.send_signal(SIGTERM);
  ASSERT_TRUE(daemon.wait_for_exit(10s).has_value());

  const auto samples = json_lines(echo.stdout_text());
  ASSERT_EQ(samples.size(), 80U);
  std::uint64_t previous_cycle = 0;
  int samples_with_walker = 0;
  int samples_with_moving_walker = 0;
  for (const auto& s : samples) {
    EXPECT_EQ(s.at("robot_id"), robot);
    EXPECT_GT(s.at("cycle").get<std::uint64_t>(), previous_cycle);
    previous_cycle = s.at("cycle").get<std::uint64_t>();
    for (const auto& t : s.at("tracks")) {
      const double r = std::hypot(t.at("x_m").get<double>(), t.at("y_m").get<double>());
      if (t.at("state") == "confirmed" && std::abs(r - 2.2) < 0.4) {
        ++samples_with_walker;
        if (t.at("is_moving").get<bool>()) ++samples_with_moving_walker;
        break;
      }
    }
  }
  std::printf("walker tracked in %d of %zu samples, as moving in %d\n", samples_with_walker,
              samples.size(), samples_with_moving_walker);
  // The first few cycles are warm-up (tracks are tentative until confirmed).
  EXPECT_GT(samples_with_walker, 60) << "of " << samples.size();
  EXPECT_GT(samples_with_moving_walker, 40) << "of " << samples.size();
}

// Health names every sensor, states the assumptions for disabled inputs, and is OK while the
// simulated sensors deliver.
TEST_F(DaemonFixture, HealthNamesSensorsAndAssumptions) {
  const int domain = unique_domain(2);
  const std::string robot = "it_health_" + std::to_string(getpid());
  ChildProcess daemon(SAFETRACKD_PATH, {"--config", write_config(robot, domain).string()},
                      dds_env(), dir, "safetrackd");
  ChildProcess echo(SAFETRACK_ECHO_PATH,
                    {"--topic", "health", "--robot-id", robot, "--domain", std::to_string(domain),
                     "--count", "3", "--timeout-s", "20"},
                    dds_env(), dir, "echo");
  ASSERT_TRUE(echo.wait_for_exit(30s).has_value());
  daemon.send_signal(SIGTERM);
  ASSERT_TRUE(daemon.wait_for_exit(10s).has_value());
  const auto samples = json_lines(echo.stdout_text());
  ASSERT_EQ(samples.size(), 3U) << echo.stderr_text();
  const auto& h = samples.back();
  EXPECT_EQ(h.at("state"), "ok");
  ASSERT_EQ(h.at("sensors").size(), 2U);
  EXPECT_EQ(h.at("sensors")[0].at("name"), "front_left");
  EXPECT_EQ(h.at("sensors")[1].at("name"), "rear_right");
  EXPECT_GT(h.at("sensors")[0].at("batches").get<int>(), 0);
  const std::string assumptions = h.at("assumptions").dump();
  EXPECT_NE(assumptions.find("joint states disabled"), std::string::npos) << assumptions;
  EXPECT_NE(assumptions.find("plan disabled"), std::string::npos) << assumptions;
}

// A sensor that stops delivering is reported stale within its deadline, and health turns to
// FAULT with a message naming it (a required sensor makes the output fail-safe).
TEST_F(DaemonFixture, LostSensorIsReportedStaleAndHealthFaults) {
  const int domain = unique_domain(9);
  const std::string robot = "it_lost_" + std::to_string(getpid());
  const auto config =
      write_config(robot, domain,
                   "fault_injection: {silence_sensor: rear_right, silence_sensor_after_s: 1.5}\n"
                   "safety: {unsafe_for_robot_use: true}\n");
  ChildProcess daemon(SAFETRACKD_PATH, {"--config", config.string()}, dds_env(), dir, "safetrackd");
  // Health comes every 0.5 s and at once on a change; the sensor goes silent after 1.5 s and is
  // stale 200 ms later (deadline_ms default).
  ChildProcess echo(SAFETRACK_ECHO_PATH,
                    {"--topic", "health", "--robot-id", robot, "--domain", std::to_string(domain),
                     "--count", "12", "--timeout-s", "30"},
                    dds_env(), dir, "echo");
  ASSERT_TRUE(echo.wait_for_exit(40s).has_value());
  daemon.send_signal(SIGTERM);
  ASSERT_TRUE(daemon.wait_for_exit(10s).has_value());
  const auto samples = json_lines(echo.stdout_text());
  ASSERT_EQ(samples.size(), 12U) << echo.stderr_text();
  // Healthy first, then the fault, and it stays. (On a slow, sanitized build the first samples
  // may be faults too: a sensor whose first scan comes later than its deadline is stale.)
  const auto first_ok = std::find_if(samples.begin(), samples.end(),
                                     [](const auto& s) { return s.at("state") == "ok"; });
  ASSERT_NE(first_ok, samples.end()) << "never healthy before the sensor went silent";
  const auto fault_after_ok =
      std::find_if(first_ok, samples.end(), [](const auto& s) { return s.at("state") == "fault"; });
  ASSERT_NE(fault_after_ok, samples.end()) << "the lost sensor never made health fault";
  EXPECT_TRUE(std::all_of(fault_after_ok, samples.end(), [](const auto& s) {
    return s.at("state") == "fault";
  })) << "health went back to ok although the sensor stayed silent";
  const auto& last = samples.back();
  EXPECT_EQ(last.at("state"), "fault");
  EXPECT_EQ(last.at("sensors")[0].at("state"), "ok");
  EXPECT_EQ(last.at("sensors")[1].at("state"), "stale");
  EXPECT_NE(last.at("messages").dump().find("rear_right"), std::string::npos) << last.dump();
  const std::string log = daemon.stdout_text() + daemon.stderr_text();
  EXPECT_NE(log.find("sensor 'rear_right' stale"), std::string::npos) << log;
}

// The safety output over DDS: RUN while the walker circles the standing robot at 2.2 m, and the
// fail-safe PROTECTIVE_STOP, naming the stale sensor, once a required sensor goes silent.
TEST_F(DaemonFixture, SafetyCommandFailsSafeWhenARequiredSensorIsLost) {
  const int domain = unique_domain(11);
  const std::string robot = "it_safety_" + std::to_string(getpid());
  const auto config =
      write_config(robot, domain,
                   "fault_injection: {silence_sensor: rear_right, silence_sensor_after_s: 2.5}\n"
                   "safety: {unsafe_for_robot_use: true}\n");
  ChildProcess daemon(SAFETRACKD_PATH, {"--config", config.string()}, dds_env(), dir, "safetrackd");
  // 20 commands a second: 100 cover the healthy start and well over a second of the fault.
  ChildProcess echo(SAFETRACK_ECHO_PATH,
                    {"--topic", "safety", "--robot-id", robot, "--domain", std::to_string(domain),
                     "--count", "100", "--timeout-s", "30"},
                    dds_env(), dir, "echo");
  ASSERT_TRUE(echo.wait_for_exit(40s).has_value());
  daemon.send_signal(SIGTERM);
  ASSERT_TRUE(daemon.wait_for_exit(10s).has_value());
  auto samples = json_lines(echo.stdout_text());
  ASSERT_EQ(samples.size(), 100U) << echo.stderr_text();
  std::sort(samples.begin(), samples.end(), [](const auto& a, const auto& b) {
    return a.at("stamp_ns").template get<std::int64_t>() <
           b.at("stamp_ns").template get<std::int64_t>();
  });
  const auto first_run = std::find_if(samples.begin(), samples.end(),
                                      [](const auto& s) { return s.at("command") == "run"; });
  ASSERT_NE(first_run, samples.end()) << "never RUN while every sensor was fresh";
  const auto& last = samples.back();
  EXPECT_EQ(last.at("command"), "protective_stop") << last.dump();
  EXPECT_EQ(last.at("reason"), "sensor_stale") << last.dump();
  EXPECT_EQ(last.at("speed_scale"), 0.0);
  EXPECT_NE(last.at("fault_bits").get<std::uint32_t>(), 0U) << last.dump();
  // Sequence numbers count up without gaps on a reliable topic.
  for (std::size_t i = 1; i < samples.size(); ++i) {
    EXPECT_EQ(samples[i].at("sequence_number").get<std::uint64_t>(),
              samples[i - 1].at("sequence_number").get<std::uint64_t>() + 1)
        << i;
  }
}

// Bad input the tracking core survives is named in health: an odometry jump beyond the
// plausibility bound resets the track velocities and says so (here injected 2 s in).
TEST_F(DaemonFixture, OdometryJumpIsReportedInHealth) {
  const int domain = unique_domain(13);
  const std::string robot = "it_jump_" + std::to_string(getpid());
  const auto config = write_config(robot, domain,
                                   "fault_injection: {odometry_jump_after_s: 2}\n"
                                   "safety: {unsafe_for_robot_use: true}\n");
  ChildProcess daemon(SAFETRACKD_PATH, {"--config", config.string()}, dds_env(), dir, "safetrackd");
  ChildProcess echo(SAFETRACK_ECHO_PATH,
                    {"--topic", "health", "--robot-id", robot, "--domain", std::to_string(domain),
                     "--count", "12", "--timeout-s", "30"},
                    dds_env(), dir, "echo");
  ASSERT_TRUE(echo.wait_for_exit(40s).has_value());
  daemon.send_signal(SIGTERM);
  ASSERT_TRUE(daemon.wait_for_exit(10s).has_value());
  const auto samples = json_lines(echo.stdout_text());
  ASSERT_EQ(samples.size(), 12U) << echo.stderr_text();
  const auto named = std::count_if(samples.begin(), samples.end(), [](const auto& s) {
    return s.at("messages").dump().find("odometry jump") != std::string::npos;
  });
  EXPECT_GT(named, 0) << "no health sample named the odometry jump";
  EXPECT_EQ(samples.front().at("messages").dump().find("odometry jump"), std::string::npos)
      << "named before the jump";
  const std::string log = daemon.stdout_text() + daemon.stderr_text();
  EXPECT_NE(log.find("odometry jump beyond the plausibility bound"), std::string::npos) << log;
  // Fault injection needs unsafe_for_robot_use, which every health sample and the log (beyond
  // the start-up assumptions, repeated every minute) state.
  for (const auto& s : samples) {
    EXPECT_NE(s.at("assumptions").dump().find("UNSAFE FOR ROBOT USE"), std::string::npos) << s;
  }
  std::istringstream lines(log);
  bool repeated = false;
  for (std::string line; std::getline(lines, line);) {
    repeated = repeated || (line.find("UNSAFE FOR ROBOT USE") != std::string::npos &&
                            line.find("assumption:") == std::string::npos);
  }
  EXPECT_TRUE(repeated) << log;
}

// systemd's side: READY=1 once running, WATCHDOG=1 while the fusion loop beats, no more pings
// once it stalls (here by fault injection), and STOPPING=1 plus exit 0 on SIGTERM.
TEST_F(DaemonFixture, NotifiesSystemdAndStopsPingingWhenFusionStalls) {
  testing::FakeSystemd systemd;
  auto env = dds_env();
  for (const std::string& kv : systemd.child_env(std::chrono::microseconds(400'000))) {
    env[kv.substr(0, kv.find('='))] = kv.substr(kv.find('=') + 1);
  }
  const std::string robot = "it_notify_" + std::to_string(getpid());
  const auto config = write_config(robot, unique_domain(3),
                                   "fault_injection: {fusion_stall_after_s: 3}\n"
                                   "safety: {unsafe_for_robot_use: true}\n");
  ChildProcess daemon(SAFETRACKD_PATH, {"--config", config.string()}, env, dir, "safetrackd");

  const auto ready = systemd.wait_for("READY=1", 10s);
  ASSERT_TRUE(ready) << daemon.stderr_text();
  // Pings while healthy (at half the 400 ms watchdog interval).
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(systemd.wait_for("WATCHDOG=1", 2s)) << i;
  // The stall clock starts before READY, so the loop stops beating at most 3 s after READY and
  // is stale 300 ms later. Read the socket all along, as systemd does: an unread datagram queue
  // holds only net.unix.max_dgram_qlen (10) messages and then blocks the sender.
  const auto ready_at =
      std::chrono::steady_clock::now() + std::chrono::nanoseconds(ready->received_ns - now_ns());
  while (std::chrono::steady_clock::now() < ready_at + 3500ms) systemd.poll(50ms);
  systemd.clear();
  while (std::chrono::steady_clock::now() < ready_at + 5000ms) systemd.poll(50ms);
  EXPECT_EQ(systemd.count("WATCHDOG=1"), 0U)
      << "the watchdog must not be fed while the fusion loop is stalled";

  daemon.send_signal(SIGTERM);
  const auto code = daemon.wait_for_exit(10s);
  ASSERT_TRUE(code.has_value());
  EXPECT_EQ(*code, 0) << daemon.stderr_text();
  systemd.poll(100ms);
  EXPECT_GE(systemd.count("STOPPING=1"), 1U);
  EXPECT_NE(daemon.stderr_text().find("watchdog"), std::string::npos);
}

// SIGINT and SIGTERM stop the daemon cleanly, with its final counters in the log.
TEST_F(DaemonFixture, StopsCleanlyOnSignalWithFinalCounters) {
  for (const int sig : {SIGTERM, SIGINT}) {
    const std::string robot = "it_stop_" + std::to_string(getpid()) + "_" + std::to_string(sig);
    ChildProcess daemon(SAFETRACKD_PATH,
                        {"--config", write_config(robot, unique_domain(4 + sig)).string()},
                        dds_env(), dir, "safetrackd" + std::to_string(sig));
    std::this_thread::sleep_for(1500ms);
    ASSERT_TRUE(daemon.running()) << daemon.stderr_text();
    const auto t0 = std::chrono::steady_clock::now();
    daemon.send_signal(sig);
    const auto code = daemon.wait_for_exit(10s);
    const auto took = std::chrono::steady_clock::now() - t0;
    ASSERT_TRUE(code.has_value());
    EXPECT_EQ(*code, 0);
    const std::string log = daemon.stdout_text() + daemon.stderr_text();
    EXPECT_NE(log.find("final: sensor 'front_left'"), std::string::npos) << log;
    EXPECT_NE(log.find("fusion cycles"), std::string::npos) << log;
    std::printf("signal %d: stopped in %.0f ms\n", sig,
                std::chrono::duration<double, std::milli>(took).count());
  }
}

// A bad configuration names every problem by its key path and exits with code 2 before
// anything starts; --check-config accepts a good one.
TEST_F(DaemonFixture, ConfigErrorsAreNamedByKeyAndExitWithCode2) {
  const auto bad = dir / "bad.yaml";
  std::ofstream(bad) << "robot_id: demo\n"
                     << "fusion:\n  grid: {resolutionm: 0.1}\n"
                     << "sensors:\n"
                     << "  - {name: a, type: sim_lidar, rate_hz: -5}\n"
                     << "  - {name: a, type: sim_lidar}\n"
                     << "simulation: {scenario: walk_around}\n";
  ChildProcess check(SAFETRACKD_PATH, {"--config", bad.string()}, {}, dir, "bad");
  const auto code = check.wait_for_exit(10s);
  ASSERT_TRUE(code.has_value());
  EXPECT_EQ(*code, 2);
  const std::string err = check.stderr_text();
  EXPECT_NE(err.find("fusion.grid.resolutionm"), std::string::npos) << err;
  EXPECT_NE(err.find("resolution_m"), std::string::npos) << err;  // the suggestion
  EXPECT_NE(err.find("sensors[0].rate_hz"), std::string::npos) << err;
  EXPECT_NE(err.find("sensors[1].name"), std::string::npos) << err;  // duplicate

  ChildProcess missing(SAFETRACKD_PATH, {"--config", (dir / "nope.yaml").string()}, {}, dir,
                       "missing");
  EXPECT_EQ(missing.wait_for_exit(10s), std::optional<int>(2));

  ChildProcess good(SAFETRACKD_PATH,
                    {"--check-config", "--config", write_config("demo", 0).string()}, {}, dir,
                    "good");
  EXPECT_EQ(good.wait_for_exit(10s), std::optional<int>(0)) << good.stderr_text();
}

}  // namespace
}  // namespace safetrack
