// Cross-process tests: dds_test_publisher and the real safetrack-echo run as separate processes
// over the loopback configuration; the JSON lines echo prints must carry the published values.
// Every wait is bounded and children are killed on timeout (ChildProcess).
#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "dds_test_support.hpp"

namespace safetrack::ipc::dds {
namespace {

using nlohmann::json;
using std::chrono::milliseconds;
using test::ChildProcess;

class EchoTest : public ::testing::Test {
 protected:
  void SetUp() override {
    test::use_loopback_config();  // inherited by the children
    domain_ = std::to_string(test::test_domain_id());
  }

  std::vector<std::string> echo(std::vector<std::string> args) const {
    args.insert(args.begin(), {SAFETRACK_ECHO_PATH, "--domain", domain_});
    return args;
  }
  std::vector<std::string> publisher(std::vector<std::string> args) const {
    args.insert(args.begin(), {SAFETRACK_DDS_TEST_PUBLISHER_PATH, "--domain", domain_});
    return args;
  }

  /// Reads JSON lines until `n` arrived or 10 s passed.
  static std::vector<json> read_json_lines(ChildProcess& child, std::size_t n) {
    std::vector<json> lines;
    const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    while (lines.size() < n && std::chrono::steady_clock::now() < end) {
      auto line = child.read_line(milliseconds(500));
      if (!line) {
        continue;
      }
      auto j = json::parse(*line, nullptr, /*allow_exceptions=*/false);
      EXPECT_FALSE(j.is_discarded()) << "not JSON: " << *line;
      lines.push_back(std::move(j));
    }
    return lines;
  }

  std::string domain_;
};

// Confirms Tracks published by one process reach safetrack-echo in another, with the right
// robot id, track ids, positions and footprints, and that echo exits 0 after --count.
TEST_F(EchoTest, TracksFromAnotherProcessArriveAsJsonLines) {
  const std::string robot = test::unique_robot_id("echo-tracks");
  ChildProcess echo_proc(
      echo({"--topic", "tracks", "--robot-id", robot, "--count", "3", "--timeout-s", "20"}));
  ASSERT_TRUE(echo_proc.started());
  ChildProcess pub(publisher({"--topic", "tracks", "--robot-id", robot, "--count", "200",
                              "--period-ms", "20", "--wait-match-s", "15"}));
  ASSERT_TRUE(pub.started());

  const std::vector<json> lines = read_json_lines(echo_proc, 3);
  ASSERT_EQ(lines.size(), 3U);
  std::uint64_t previous_cycle = 0;
  for (const json& j : lines) {
    EXPECT_EQ(j.at("topic"), "safetrack/tracks");
    EXPECT_EQ(j.at("robot_id"), robot);
    const std::uint64_t k = j.at("cycle").get<std::uint64_t>();
    EXPECT_GT(k, previous_cycle) << "cycles arrive in order";
    previous_cycle = k;
    EXPECT_EQ(j.at("stamp_ns").get<std::int64_t>(), static_cast<std::int64_t>(1000 + k));
    EXPECT_DOUBLE_EQ(j.at("cell_size_m").get<double>(), 0.1);
    EXPECT_DOUBLE_EQ(j.at("grid_origin_x_m").get<double>(), -5.0);
    const json& tracks = j.at("tracks");
    ASSERT_EQ(tracks.size(), 3U);
    for (std::uint64_t t = 0; t < 3; ++t) {
      const json& tr = tracks.at(t);
      EXPECT_EQ(tr.at("id").get<std::uint64_t>(), 100 * k + t + 1);
      EXPECT_DOUBLE_EQ(tr.at("x_m").get<double>(), static_cast<double>(k) + 0.25 * t);
      EXPECT_DOUBLE_EQ(tr.at("y_m").get<double>(), -0.5 * t);
      EXPECT_DOUBLE_EQ(tr.at("vy_mps").get<double>(), 0.2);
      EXPECT_EQ(tr.at("state"), "confirmed");
      EXPECT_EQ(tr.at("is_moving").get<bool>(), t != 0);
      EXPECT_EQ(tr.at("dynamic_candidate").get<bool>(), t == 1);
      EXPECT_EQ(tr.at("static_background").get<bool>(), t == 2);
      EXPECT_EQ(tr.at("structure_id").get<std::uint64_t>(), t == 2 ? 7U : 0U);
      const int ij = static_cast<int>(t);
      EXPECT_EQ(tr.at("footprint"),
                json::parse("[[" + std::to_string(ij) + "," + std::to_string(-ij) + "],[" +
                            std::to_string(ij + 1) + "," + std::to_string(-ij) + "]]"));
    }
  }
  EXPECT_EQ(echo_proc.wait(milliseconds(5000)), 0);
  pub.signal(SIGTERM);
  EXPECT_EQ(pub.wait(milliseconds(5000)), 0);
}

// Confirms echo's --robot-id filter across processes: with two robots publishing safety
// commands, only the requested robot's commands are printed, with their content.
TEST_F(EchoTest, EchoPrintsOnlyTheRequestedRobot) {
  const std::string robot = test::unique_robot_id("echo-mine");
  const std::string other = test::unique_robot_id("echo-other");
  ChildProcess echo_proc(
      echo({"--topic", "safety", "--robot-id", robot, "--count", "5", "--timeout-s", "20"}));
  ChildProcess pub_other(publisher({"--topic", "safety", "--robot-id", other, "--count", "0",
                                    "--period-ms", "10", "--wait-match-s", "0"}));
  ChildProcess pub_mine(publisher({"--topic", "safety", "--robot-id", robot, "--count", "0",
                                   "--period-ms", "10", "--wait-match-s", "0"}));
  ASSERT_TRUE(echo_proc.started() && pub_other.started() && pub_mine.started());

  const std::vector<json> lines = read_json_lines(echo_proc, 5);
  ASSERT_EQ(lines.size(), 5U);
  for (const json& j : lines) {
    EXPECT_EQ(j.at("topic"), "safetrack/safety_command");
    EXPECT_EQ(j.at("robot_id"), robot);
    EXPECT_EQ(j.at("command"), "slow");
    EXPECT_EQ(j.at("reason"), "track");
    EXPECT_DOUBLE_EQ(j.at("speed_scale").get<double>(), 0.5);
    // The publisher's k-th command has track_id k, and the writer numbers it k as well.
    EXPECT_EQ(j.at("track_id"), j.at("sequence_number"));
    EXPECT_TRUE(j.at("time_to_collision_s").is_null()) << "+inf prints as null";
  }
  EXPECT_EQ(echo_proc.wait(milliseconds(5000)), 0);
  pub_mine.signal(SIGTERM);
  pub_other.signal(SIGTERM);
  EXPECT_EQ(pub_mine.wait(milliseconds(5000)), 0);
  EXPECT_EQ(pub_other.wait(milliseconds(5000)), 0);
}

// Confirms a health report published before echo starts still reaches it (transient local).
TEST_F(EchoTest, LateEchoGetsTheCurrentHealthReport) {
  const std::string robot = test::unique_robot_id("echo-health");
  // One report, then the publisher stays alive (period 20 s) so its history is available.
  ChildProcess pub(publisher({"--topic", "health", "--robot-id", robot, "--count", "1",
                              "--period-ms", "10000", "--wait-match-s", "0"}));
  ASSERT_TRUE(pub.started());
  std::this_thread::sleep_for(milliseconds(300));
  ChildProcess echo_proc(
      echo({"--topic", "health", "--robot-id", robot, "--count", "1", "--timeout-s", "15"}));
  const std::vector<json> lines = read_json_lines(echo_proc, 1);
  ASSERT_EQ(lines.size(), 1U);
  EXPECT_EQ(lines[0].at("state"), "degraded");
  EXPECT_EQ(lines[0].at("sensors").at(0).at("name"), "front_lidar");
  EXPECT_EQ(lines[0].at("assumptions").at(0), "odometry disabled: robot assumed stationary");
  EXPECT_EQ(echo_proc.wait(milliseconds(5000)), 0);
  pub.signal(SIGTERM);
  EXPECT_EQ(pub.wait(milliseconds(5000)), 0);
}

// Confirms echo exits 1 when --count samples do not arrive before --timeout-s, printing nothing.
TEST_F(EchoTest, TimeoutBeforeCountExitsWithOne) {
  ChildProcess echo_proc(echo({"--topic", "all", "--robot-id", test::unique_robot_id("nobody"),
                               "--count", "1", "--timeout-s", "0.5"}));
  ASSERT_TRUE(echo_proc.started());
  EXPECT_EQ(echo_proc.read_line(milliseconds(3000)), std::nullopt);
  EXPECT_EQ(echo_proc.wait(milliseconds(5000)), 1);
}

// Confirms echo stops cleanly (exit 0) on SIGTERM and SIGINT when no --count was given.
TEST_F(EchoTest, SignalsStopEchoCleanly) {
  for (int sig : {SIGTERM, SIGINT}) {
    ChildProcess echo_proc(echo({"--robot-id", test::unique_robot_id("signal")}));
    ASSERT_TRUE(echo_proc.started());
    std::this_thread::sleep_for(milliseconds(1000));  // running, not merely started
    echo_proc.signal(sig);
    EXPECT_EQ(echo_proc.wait(milliseconds(3000)), 0) << "signal " << sig;
  }
}

// Confirms usage errors exit with 2.
TEST_F(EchoTest, UsageErrorExitsWithTwo) {
  ChildProcess echo_proc(echo({"--topic", "no-such-topic"}));
  ASSERT_TRUE(echo_proc.started());
  EXPECT_EQ(echo_proc.wait(milliseconds(3000)), 2);
}

}  // namespace
}  // namespace safetrack::ipc::dds
