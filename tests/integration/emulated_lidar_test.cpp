// The daemon on real drivers through real sockets: safetrack-sick-emulator and
// safetrack-hokuyo-emulator as child processes on 127.0.0.1 (ray-casting the simulator's
// walk_around world from the demo robot's two corner mounts), a real safetrackd with sensor types
// sick and hokuyo, and real safetrack-echo processes reading tracks and health over DDS on
// loopback. Every wait is bounded; nothing asserts a duration.
#include <gtest/gtest.h>
#include <signal.h>
#include <time.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <ostream>
#include <sstream>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "child_process.hpp"

namespace safetrack {
namespace {

using namespace std::chrono_literals;
using nlohmann::json;
using test::ChildProcess;

/// A DDS domain of its own per test and process (the scheme of daemon_process_test.cpp, other
/// offsets), so parallel tests never hear each other.
int unique_domain(int test_index) {
  return 100 + (getpid() * 7 + test_index) % 120;
}

/// The complete JSON lines of `text` (a line still being written is left out).
std::vector<json> json_lines(const std::string& text) {
  std::vector<json> out;
  std::size_t begin = 0;
  for (std::size_t end = text.find('\n'); end != std::string::npos;
       begin = end + 1, end = text.find('\n', begin)) {
    if (end > begin) out.push_back(json::parse(text.substr(begin, end - begin)));
  }
  return out;
}

enum class Lidar { kSick = 0, kHokuyo = 1 };  ///< value = sensor index = bit in sensor_mask

void PrintTo(Lidar l, std::ostream* os) {
  *os << (l == Lidar::kSick ? "sick" : "hokuyo");
}

const char* sensor_name(Lidar l) {
  return l == Lidar::kSick ? "front_left" : "rear_right";
}

struct EmulatedLidarFixture : ::testing::Test {
  EmulatedLidarFixture() : dir(test::make_temp_dir("safetrack-emu-it")) {}
  ~EmulatedLidarFixture() override {
    // Children first (their destructors kill them), then their output.
    echoes.clear();
    daemon.reset();
    emulators[0].reset();
    emulators[1].reset();
    std::filesystem::remove_all(dir);
  }

  std::map<std::string, std::string> dds_env() const {
    return {{"CYCLONEDDS_URI", std::string("file://") + CYCLONEDDS_LOOPBACK_CONFIG}};
  }

  /// Starts the emulator of `lidar` on `port` (0 = ephemeral) and returns the port it listens
  /// on, from its first stdout line; 0 when it did not come up within 10 s. `world`: scenario
  /// and mount arguments (default: walk_around from the demo robot's corner of that lidar).
  int start_emulator(Lidar lidar, int port, const std::vector<std::string>& extra = {},
                     const std::vector<std::string>& world = {}) {
    const int i = static_cast<int>(lidar);
    std::vector<std::string> args{"--port", std::to_string(port)};
    if (!world.empty()) {
      args.insert(args.end(), world.begin(), world.end());
    } else if (lidar == Lidar::kSick) {
      args.insert(args.end(), {"--scenario", "walk_around", "--mount", "0.4,0.3,0.2,45"});
    } else {
      args.insert(args.end(), {"--scenario", "walk_around", "--mount=-0.4,-0.3,0.2,-135"});
    }
    args.insert(args.end(), extra.begin(), extra.end());
    const std::string label = std::string(lidar == Lidar::kSick ? "sick" : "hokuyo") + "-emu" +
                              std::to_string(++emulator_starts[i]);
    emulators[i] = std::make_unique<ChildProcess>(
        lidar == Lidar::kSick ? SICK_EMULATOR_PATH : HOKUYO_EMULATOR_PATH, args,
        std::map<std::string, std::string>{}, dir, label);
    const auto until = std::chrono::steady_clock::now() + 10s;
    while (std::chrono::steady_clock::now() < until) {
      const std::string out = emulators[i]->stdout_text();
      const auto nl = out.find('\n');
      if (nl != std::string::npos) return std::stoi(out.substr(0, nl));
      if (!emulators[i]->running()) break;
      std::this_thread::sleep_for(20ms);
    }
    ADD_FAILURE() << label << " did not print its port: " << emulators[i]->stderr_text();
    return 0;
  }

  /// Both lidars on their emulators; reconnect backoffs short so a test does not wait long.
  std::filesystem::path write_config(const std::string& robot_id, int domain, int sick_port,
                                     int hokuyo_port, const std::string& extra_yaml = {}) {
    const auto path = dir / "config.yaml";
    std::ofstream(path) << "robot_id: " << robot_id << "\n"
                        << "dds: {domain_id: " << domain << "}\n"
                        << "realtime: {lock_memory: false}\n"
                        << "sensors:\n"
                        << "  - name: front_left\n    type: sick\n    rate_hz: 15\n"
                        << "    mount: {x_m: 0.4, y_m: 0.3, z_m: 0.2, yaw_deg: 45}\n"
                        << "    sick: {host: 127.0.0.1, port: " << sick_port
                        << ", max_beams: 811, reconnect_max_s: 0.5}\n"
                        << "  - name: rear_right\n    type: hokuyo\n    rate_hz: 40\n"
                        << "    mount: {x_m: -0.4, y_m: -0.3, z_m: 0.2, yaw_deg: -135}\n"
                        << "    hokuyo: {host: 127.0.0.1, port: " << hokuyo_port
                        << ", backoff_max_s: 0.5}\n"
                        << "robot: {mobile: false}\n"
                        << "inputs: {odometry: {enabled: false}}\n"
                        << extra_yaml;
    return path;
  }

  /// Emulators, then the daemon on them.
  void start_all(const std::string& robot, int domain,
                 const std::vector<std::string>& sick_extra = {},
                 const std::vector<std::string>& hokuyo_extra = {},
                 const std::string& extra_yaml = {}) {
    ports[0] = start_emulator(Lidar::kSick, 0, sick_extra);
    ports[1] = start_emulator(Lidar::kHokuyo, 0, hokuyo_extra);
    ASSERT_NE(ports[0], 0);
    ASSERT_NE(ports[1], 0);
    daemon = std::make_unique<ChildProcess>(
        SAFETRACKD_PATH,
        std::vector<std::string>{
            "--config", write_config(robot, domain, ports[0], ports[1], extra_yaml).string()},
        dds_env(), dir, "safetrackd");
  }

  ChildProcess& start_echo(const std::string& topic, const std::string& robot, int domain,
                           int count, int timeout_s) {
    echoes.push_back(std::make_unique<ChildProcess>(
        SAFETRACK_ECHO_PATH,
        std::vector<std::string>{"--topic", topic, "--robot-id", robot, "--domain",
                                 std::to_string(domain), "--count", std::to_string(count),
                                 "--timeout-s", std::to_string(timeout_s)},
        dds_env(), dir, topic + "-echo" + std::to_string(echoes.size())));
    return *echoes.back();
  }

  /// Waits up to `timeout` for a sample of `echo` stamped after `after_ns` that satisfies
  /// `pred`; returns it. (By stamp, not by arrival: a late joiner may also be handed a
  /// historical sample after live ones.)
  static std::optional<json> wait_for_sample(ChildProcess& echo, std::int64_t after_ns,
                                             const std::function<bool(const json&)>& pred,
                                             std::chrono::milliseconds timeout) {
    const auto until = std::chrono::steady_clock::now() + timeout;
    for (;;) {
      for (const json& s : json_lines(echo.stdout_text())) {
        if (s.at("stamp_ns").get<std::int64_t>() > after_ns && pred(s)) return s;
      }
      if (std::chrono::steady_clock::now() >= until || !echo.running()) return std::nullopt;
      std::this_thread::sleep_for(50ms);
    }
  }

  static std::int64_t stamp(const json& sample) {
    return sample.at("stamp_ns").get<std::int64_t>();
  }
  static const json& sensor_of(const json& health, Lidar l) {
    return health.at("sensors").at(static_cast<std::size_t>(l));
  }
  /// OK and delivering (before its first batch a sensor counts as fresh for one deadline).
  static bool sensor_ok(const json& health, Lidar l) {
    const json& s = sensor_of(health, l);
    return s.at("state") == "ok" && s.at("batches").get<std::uint64_t>() > 0;
  }
  static bool all_ok(const json& h) {
    return h.at("state") == "ok" && sensor_ok(h, Lidar::kSick) && sensor_ok(h, Lidar::kHokuyo);
  }

  /// Confirmed tracks per sensor_mask value over the samples of a tracks echo.
  static std::map<std::uint32_t, int> confirmed_by_mask(const std::vector<json>& samples) {
    std::map<std::uint32_t, int> out;
    for (const json& s : samples) {
      for (const json& t : s.at("tracks")) {
        if (t.at("state") == "confirmed") ++out[t.at("sensor_mask").get<std::uint32_t>()];
      }
    }
    return out;
  }
  static int confirmed_seen_by(const std::vector<json>& samples, Lidar l) {
    int n = 0;
    for (const auto& [mask, count] : confirmed_by_mask(samples)) {
      if ((mask >> static_cast<int>(l)) & 1U) n += count;
    }
    return n;
  }

  /// SIGTERM to the daemon: it must stop with 0; returns its log.
  std::string stop_daemon() {
    daemon->send_signal(SIGTERM);
    const auto code = daemon->wait_for_exit(15s);
    EXPECT_TRUE(code.has_value()) << "safetrackd did not stop";
    if (code) {
      EXPECT_EQ(*code, 0) << daemon->stderr_text();
    }
    return daemon->stdout_text() + daemon->stderr_text();
  }

  std::filesystem::path dir;
  std::unique_ptr<ChildProcess> emulators[2];
  int emulator_starts[2] = {0, 0};
  int ports[2] = {0, 0};
  std::unique_ptr<ChildProcess> daemon;
  std::vector<std::unique_ptr<ChildProcess>> echoes;
};

// Both lidars deliver through their real drivers, and the fused tracks say so: the person walking
// around the robot is seen by the SICK (bit 0), the Hokuyo (bit 1) and, where the fields of view
// overlap, by both (mask 3).
TEST_F(EmulatedLidarFixture, TracksArriveFromBothLidars) {
  const int domain = unique_domain(31);
  const std::string robot = "it_emu_tracks_" + std::to_string(getpid());
  start_all(robot, domain);
  ChildProcess& health = start_echo("health", robot, domain, 0, 30);
  const auto ok = wait_for_sample(health, 0, all_ok, 20s);
  ASSERT_TRUE(ok.has_value()) << "never healthy: " << health.stdout_text() << stop_daemon();
  ChildProcess& tracks = start_echo("tracks", robot, domain, 80, 30);
  const auto tracks_exit = tracks.wait_for_exit(40s);
  ASSERT_TRUE(tracks_exit.has_value()) << "safetrack-echo did not finish";
  EXPECT_EQ(*tracks_exit, 0) << tracks.stderr_text();
  const std::string log = stop_daemon();

  const auto samples = json_lines(tracks.stdout_text());
  ASSERT_EQ(samples.size(), 80U);
  const auto by_mask = confirmed_by_mask(samples);
  for (const auto& [mask, count] : by_mask) std::printf("sensor_mask %u: %d\n", mask, count);
  EXPECT_GT(confirmed_seen_by(samples, Lidar::kSick), 0);
  EXPECT_GT(confirmed_seen_by(samples, Lidar::kHokuyo), 0);
  EXPECT_TRUE(by_mask.count(3U) > 0) << "no track detected by both lidars";
  const json& h = *ok;
  EXPECT_EQ(sensor_of(h, Lidar::kSick).at("name"), "front_left");
  EXPECT_EQ(sensor_of(h, Lidar::kHokuyo).at("name"), "rear_right");
  EXPECT_NE(log.find("sensor 'front_left': sick at 127.0.0.1:"), std::string::npos) << log;
  EXPECT_NE(log.find("sensor 'rear_right': hokuyo at 127.0.0.1:"), std::string::npos) << log;
}

// A lost device: its emulator is killed, the sensor turns faulted with its cause (the connection
// lost, then refused) and health to FAULT naming it;
// the emulator comes back on the same port, the driver reconnects by itself, the sensor is OK
// again and its tracks resume.
class EmulatorRestart : public EmulatedLidarFixture, public ::testing::WithParamInterface<Lidar> {};

TEST_P(EmulatorRestart, DisconnectIsStaleThenReconnectResumesTracks) {
  const Lidar lost = GetParam();
  const Lidar other = lost == Lidar::kSick ? Lidar::kHokuyo : Lidar::kSick;
  const std::string name = sensor_name(lost);
  const int domain = unique_domain(32 + static_cast<int>(lost));
  const std::string robot = "it_emu_restart_" + name + "_" + std::to_string(getpid());
  start_all(robot, domain);
  ChildProcess& health = start_echo("health", robot, domain, 0, 90);
  const auto ok = wait_for_sample(health, 0, all_ok, 20s);
  ASSERT_TRUE(ok.has_value()) << "never healthy: " << health.stdout_text() << stop_daemon();

  const auto i = static_cast<std::size_t>(lost);
  emulators[i]->kill_now();
  const auto stale = wait_for_sample(
      health, stamp(*ok),
      [&](const json& h) {
        return h.at("state") == "fault" && sensor_of(h, lost).at("state") == "faulted";
      },
      15s);
  ASSERT_TRUE(stale.has_value()) << "never reported faulted: " << health.stdout_text()
                                 << stop_daemon();
  const json& stale_sample = *stale;
  const std::string messages = stale_sample.at("messages").dump();
  EXPECT_NE(messages.find("sensor '" + name + "' faulted: connection"), std::string::npos)
      << stale_sample.dump();
  EXPECT_EQ(sensor_of(stale_sample, other).at("state"), "ok") << stale_sample.dump();

  ASSERT_EQ(start_emulator(lost, ports[i]), ports[i]) << "restart on the same port failed";
  const auto back = wait_for_sample(
      health, stamp(*stale),
      [&](const json& h) {
        return all_ok(h) && sensor_of(h, lost).at("reconnects").get<std::uint64_t>() > 0;
      },
      30s);
  ASSERT_TRUE(back.has_value()) << "never recovered: " << health.stdout_text() << stop_daemon();

  ChildProcess& tracks = start_echo("tracks", robot, domain, 60, 30);
  const auto tracks_exit = tracks.wait_for_exit(40s);
  ASSERT_TRUE(tracks_exit.has_value());
  EXPECT_EQ(*tracks_exit, 0) << tracks.stderr_text();
  const std::string log = stop_daemon();
  const auto samples = json_lines(tracks.stdout_text());
  EXPECT_GT(confirmed_seen_by(samples, lost), 0) << "no track from " << name << " after reconnect";
  // The loss is logged with its cause (the driver's verdict wins over plain staleness).
  EXPECT_NE(log.find("sensor '" + name + "' faulted: connection"), std::string::npos) << log;
  EXPECT_NE(log.find("sensor '" + name + "': driver fault: connection"), std::string::npos) << log;
  EXPECT_NE(log.find("fusion healthy"), std::string::npos) << log;
}

INSTANTIATE_TEST_SUITE_P(BothLidars, EmulatorRestart,
                         ::testing::Values(Lidar::kSick, Lidar::kHokuyo), [](const auto& info) {
                           return std::string(info.param == Lidar::kSick ? "Sick" : "Hokuyo");
                         });

/// The number before " `what`" in `text` ("... 412 scans written, ..."), if any. Plain string
/// search: std::regex trips gcc 12's -Wmaybe-uninitialized in the sanitized -O1 build.
std::optional<std::uint64_t> count_before(std::string_view text, std::string_view what) {
  const std::string key = " " + std::string(what);
  for (std::size_t at = text.find(key); at != std::string_view::npos; at = text.find(key, at + 1)) {
    std::size_t begin = at;
    while (begin > 0 && text[begin - 1] >= '0' && text[begin - 1] <= '9') --begin;
    if (begin < at) return std::stoull(std::string(text.substr(begin, at - begin)));
  }
  return std::nullopt;
}

// Issue 12, "no scan lost, none read late": each lidar at its device's own rate (SICK 15 Hz,
// Hokuyo 40 Hz), the emulator writing every telegram in pieces, the daemon's rate_hz equal to the
// device rate. Every scan the emulator sent is fused and no drop counter moves.
//
// The window is the whole connection, so nothing is in flight at its ends: at the start the
// emulator streams only after the daemon subscribed (scans_sent and the driver's count both start
// with that session, checked to be the only one); at the end the emulator is stopped, and a scan
// it had not handed to the kernel whole (scans_sent - scans_written, its own count) never reached
// the daemon, while every written one is in the daemon's socket before the emulator's FIN and is
// read before it. So health must reach telegrams == fused == scans_written exactly. (Before
// issue 12, each poll kept only the newest scan: this lost 3-12 % of the Hokuyo's scans and, with
// the jitter, 16-17 % of the SICK's.)
class EveryScanFused : public EmulatedLidarFixture, public ::testing::WithParamInterface<Lidar> {};

TEST_P(EveryScanFused, AtTheDeviceRateWithSplitWrites) {
  const Lidar lidar = GetParam();
  const std::string name = sensor_name(lidar);
  const int domain = unique_domain(40 + static_cast<int>(lidar));
  const std::string robot = "it_emu_every_" + name + "_" + std::to_string(getpid());
  // The SICK emulator's scans also leave it up to 20 ms late, as a real TiM's do (the recording
  // of issue 12): its clock is otherwise the host's, and a poll would beat against it steadily.
  start_all(robot, domain, {"--split-writes", "--latency-jitter-ms", "20"}, {"--split-writes"});
  ChildProcess& health = start_echo("health", robot, domain, 0, 110);
  const auto ok = wait_for_sample(health, 0, all_ok, 20s);
  ASSERT_TRUE(ok.has_value()) << "never healthy: " << health.stdout_text() << stop_daemon();
  // Enough scans that a loss of a few percent shows: 200 (13 s of SICK, 5 s of Hokuyo).
  const auto streamed = wait_for_sample(
      health, stamp(*ok),
      [&](const json& h) { return sensor_of(h, lidar).at("batches").get<std::uint64_t>() >= 200; },
      40s);
  ASSERT_TRUE(streamed.has_value())
      << "not 200 scans fused: " << health.stdout_text() << stop_daemon();

  const auto i = static_cast<std::size_t>(lidar);
  emulators[i]->send_signal(SIGTERM);
  const auto code = emulators[i]->wait_for_exit(10s);
  ASSERT_TRUE(code.has_value()) << "emulator did not stop";
  const std::string emu_log = emulators[i]->stderr_text();
  const auto sent = count_before(emu_log, "scans");
  const auto written = count_before(emu_log, "scans written");
  const auto connections = count_before(emu_log, "connections");
  ASSERT_TRUE(sent && written && connections) << emu_log;
  EXPECT_EQ(*connections, 1U) << "the daemon reconnected: scans cut at a reconnect may be lost";
  std::printf("%s: emulator sent %llu scans, %llu written whole\n", name.c_str(),
              static_cast<unsigned long long>(*sent), static_cast<unsigned long long>(*written));

  // Bounded wait for the pipeline to drain; passing does not depend on how long it takes.
  const auto all = wait_for_sample(
      health, stamp(*streamed),
      [&](const json& h) {
        return sensor_of(h, lidar).at("batches").get<std::uint64_t>() >= *written;
      },
      20s);
  const auto samples = json_lines(health.stdout_text());
  ASSERT_FALSE(samples.empty());
  const json& last = all ? *all : samples.back();
  const json& s = sensor_of(last, lidar);
  std::printf("%s: health %s\n", name.c_str(), s.dump().c_str());
  EXPECT_EQ(s.at("batches").get<std::uint64_t>(), *written) << s.dump();
  EXPECT_EQ(s.at("fused").get<std::uint64_t>(), *written) << s.dump();
  EXPECT_EQ(s.at("telegrams").get<std::uint64_t>(), *written) << s.dump();
  EXPECT_EQ(s.at("dropped_superseded").get<std::uint64_t>(), 0U) << s.dump();
  EXPECT_EQ(s.at("dropped_ring_full").get<std::uint64_t>(), 0U) << s.dump();
  EXPECT_EQ(s.at("dropped_stamp_refused").get<std::uint64_t>(), 0U) << s.dump();
  EXPECT_EQ(s.at("drops").get<std::uint64_t>(), 0U) << s.dump();
  EXPECT_EQ(s.at("malformed").get<std::uint64_t>(), 0U) << s.dump();
  // The other lidar, still streaming, lost nothing either (scans on their way aside).
  const json& o = sensor_of(last, lidar == Lidar::kSick ? Lidar::kHokuyo : Lidar::kSick);
  EXPECT_EQ(o.at("dropped_superseded").get<std::uint64_t>(), 0U) << o.dump();
  EXPECT_EQ(o.at("dropped_ring_full").get<std::uint64_t>(), 0U) << o.dump();
  EXPECT_EQ(o.at("dropped_stamp_refused").get<std::uint64_t>(), 0U) << o.dump();
  const std::string log = stop_daemon();
  EXPECT_NE(
      log.find("final: sensor '" + name + "': " + std::to_string(*written) + " batches fused"),
      std::string::npos)
      << log;
  // Every batch carried the kernel receive stamp of its telegram (BatchHeader.received_ns != 0):
  // the sensor thread's receive -> commit figures count each one.
  EXPECT_NE(log.find("sensor '" + name + "': socket receive -> ring commit over " +
                     std::to_string(*written) + " batches"),
            std::string::npos)
      << log;
}

INSTANTIATE_TEST_SUITE_P(BothLidars, EveryScanFused,
                         ::testing::Values(Lidar::kSick, Lidar::kHokuyo), [](const auto& info) {
                           return std::string(info.param == Lidar::kSick ? "Sick" : "Hokuyo");
                         });

// A scan the ring has no slot for is still taken from the socket (so the next one is not read
// late) and counted as dropped_ring_full. With the fusion loop stalled (fault injection), each
// lidar's 16-slot ring fills and stays full, and every later scan is counted: none vanishes,
// telegrams == fused + dropped_ring_full + the 16 still in the ring, and telegrams == the scans
// the emulator wrote.
TEST_F(EmulatedLidarFixture, ScansWithoutARingSlotAreCountedNotLost) {
  const int domain = unique_domain(45);
  const std::string robot = "it_emu_ringfull_" + std::to_string(getpid());
  start_all(robot, domain, {}, {},
            "fault_injection: {fusion_stall_after_s: 6}\nsafety: {unsafe_for_robot_use: true}\n");
  ChildProcess& health = start_echo("health", robot, domain, 0, 60);
  const auto ok = wait_for_sample(health, 0, all_ok, 20s);
  ASSERT_TRUE(ok.has_value()) << "never healthy: " << health.stdout_text() << stop_daemon();
  // The stall begins 6 s after the start; well after it both rings are full. (A shorter wait
  // can only make the dropped_ring_full > 0 check below fail, never pass wrongly.)
  std::this_thread::sleep_for(10s);
  std::uint64_t written[2] = {0, 0};
  for (const Lidar l : {Lidar::kSick, Lidar::kHokuyo}) {
    const auto i = static_cast<std::size_t>(l);
    emulators[i]->send_signal(SIGTERM);
    ASSERT_TRUE(emulators[i]->wait_for_exit(10s).has_value());
    const auto w = count_before(emulators[i]->stderr_text(), "scans written");
    ASSERT_TRUE(w.has_value()) << emulators[i]->stderr_text();
    written[i] = *w;
  }
  std::this_thread::sleep_for(1s);  // the drivers read to the end of their sockets
  const std::string log = stop_daemon();
  for (const Lidar l : {Lidar::kSick, Lidar::kHokuyo}) {
    const std::string name = sensor_name(l);
    const std::string head = "final: sensor '" + name + "': ";
    const std::size_t at = log.find(head);
    ASSERT_NE(at, std::string::npos) << log;
    const std::string_view line = std::string_view(log).substr(
        at, log.find('\n', at) == std::string::npos ? std::string::npos : log.find('\n', at) - at);
    const auto count = [&](std::string_view what) {
      const std::optional<std::uint64_t> n = count_before(line, what);
      EXPECT_TRUE(n.has_value()) << "no '" << what << "' in: " << line;
      return n.value_or(0);
    };
    const std::uint64_t fused = count("batches fused");
    const std::uint64_t telegrams = count("scan telegrams received");
    const std::uint64_t superseded = count("superseded in the driver");
    const std::uint64_t no_slot = count("without a ring slot");
    std::printf("%s: %.*s\n", name.c_str(), static_cast<int>(line.size()), line.data());
    EXPECT_EQ(telegrams, written[static_cast<std::size_t>(l)]) << name;
    EXPECT_GT(no_slot, 0U) << name << ": the ring never filled";
    EXPECT_EQ(telegrams, fused + no_slot + 16U) << name;
    EXPECT_EQ(superseded, 0U) << name;
  }
}

// A blinded required lidar (a covered window: fresh scans without a single echo) is not free
// space: health names it blind with the cause, the command is the fail-safe one with reason
// sensor_fault, and the log says why. The other lidar stays OK.
TEST_F(EmulatedLidarFixture, BlindedRequiredLidarIsBlindAndFailsSafe) {
  const int domain = unique_domain(35);
  const std::string robot = "it_emu_blind_" + std::to_string(getpid());
  start_all(robot, domain, {"--blinded"});
  ChildProcess& health = start_echo("health", robot, domain, 0, 60);
  ChildProcess& safety = start_echo("safety", robot, domain, 0, 60);
  const auto blind = wait_for_sample(
      health, 0,
      [](const json& h) {
        const json& s = sensor_of(h, Lidar::kSick);
        return h.at("state") == "fault" && s.at("state") == "blind" &&
               s.at("batches").get<std::uint64_t>() > 0 && sensor_ok(h, Lidar::kHokuyo);
      },
      30s);
  ASSERT_TRUE(blind.has_value()) << "never blind: " << health.stdout_text() << stop_daemon();
  EXPECT_NE(blind->at("messages")
                .dump()
                .find("sensor 'front_left' blind: too few valid returns (required: fail-safe)"),
            std::string::npos)
      << blind->dump();
  // Every command decided on the blind sensor is the fail-safe one, never RUN.
  const auto stop = wait_for_sample(
      safety, stamp(*blind),
      [](const json& c) {
        return c.at("command") == "protective_stop" && c.at("reason") == "sensor_fault";
      },
      10s);
  ASSERT_TRUE(stop.has_value()) << safety.stdout_text() << stop_daemon();
  const std::string log = stop_daemon();
  for (const json& c : json_lines(safety.stdout_text())) {
    if (stamp(c) >= stamp(*blind)) {
      EXPECT_NE(c.at("command"), "run") << c.dump();
    }
  }
  EXPECT_NE(log.find("sensor 'front_left' blind: too few valid returns"), std::string::npos) << log;
}

// Corrupted telegrams (the emulators' --corrupt-every): each is skipped and counted by its
// driver (health `malformed`, and the log), the sensors stay OK and tracking goes on.
TEST_F(EmulatedLidarFixture, CorruptedTelegramsAreCountedAndTrackingContinues) {
  const int domain = unique_domain(34);
  const std::string robot = "it_emu_corrupt_" + std::to_string(getpid());
  start_all(robot, domain, {"--corrupt-every", "5"}, {"--corrupt-every", "10"});
  ChildProcess& health = start_echo("health", robot, domain, 0, 60);
  const auto counted = wait_for_sample(
      health, 0,
      [](const json& h) {
        return all_ok(h) && sensor_of(h, Lidar::kSick).at("malformed").get<std::uint64_t>() > 0 &&
               sensor_of(h, Lidar::kHokuyo).at("malformed").get<std::uint64_t>() > 0;
      },
      30s);
  ASSERT_TRUE(counted.has_value())
      << "corruption never counted while healthy: " << health.stdout_text() << stop_daemon();
  ChildProcess& tracks = start_echo("tracks", robot, domain, 60, 30);
  const auto tracks_exit = tracks.wait_for_exit(40s);
  ASSERT_TRUE(tracks_exit.has_value());
  EXPECT_EQ(*tracks_exit, 0) << tracks.stderr_text();
  const std::string log = stop_daemon();

  const auto samples = json_lines(tracks.stdout_text());
  EXPECT_GT(confirmed_seen_by(samples, Lidar::kSick), 0);
  EXPECT_GT(confirmed_seen_by(samples, Lidar::kHokuyo), 0);
  EXPECT_NE(log.find("sensor 'front_left': malformed telegram skipped"), std::string::npos) << log;
  EXPECT_NE(log.find("sensor 'rear_right': malformed telegram skipped"), std::string::npos) << log;
  // The emulators did corrupt what they sent (the counts are theirs, not the driver's).
  for (auto& emu : emulators) {
    emu->send_signal(SIGTERM);
    ASSERT_TRUE(emu->wait_for_exit(10s).has_value());
    EXPECT_EQ(emu->stderr_text().find(" 0 corrupted"), std::string::npos) << emu->stderr_text();
  }
}

// Measurement time through the real SICK driver (issue 13): the emulator with a target walking
// to and fro along the device's x axis at a known speed (its position evaluated at the host
// CLOCK_MONOTONIC time of each scan's beam 0, which the SICK driver's clock model maps the
// device's time stamp to; both processes share the host's monotonic clock, so the truth at any
// stamp is known here), a real safetrackd reading it over TCP, and a real Cyclone DDS subscriber
// (safetrack-echo) reading Tracks. The published position of the target's track is compared with
// the truth at the published stamp_ns.
//
// The visible arc of the cylinder puts its measured centroid a constant distance short of the
// centre (towards the sensor) in both directions of walking; a lag (the track showing where the
// target was some time before stamp_ns) shifts it towards where the target came from: short of
// the truth walking away, beyond it walking back. So half the difference of the mean errors of
// the two directions is the lag's share alone (speed x lag), whatever the arc's offset; it is
// held to a position bound. No timing is asserted; every wait is bounded.
namespace walk {
constexpr double kMountX = 0.3;  // the device at base (0.3, 0), yaw 0: base x = 0.3 + device x
constexpr double kNear = 1.5;    // device x of the turning points; the static_only world's
constexpr double kFar = 4.5;     // table is 2 m to the side of this line, nothing else near it
constexpr double kSpeed = 1.5;   // [m/s]
constexpr double kLegS = (kFar - kNear) / kSpeed;

std::int64_t mono_now_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000LL + ts.tv_nsec;
}

/// Device x of the target's centre at host monotonic t (the emulator's triangle wave).
double target_x(std::int64_t origin_ns, std::int64_t t_ns) {
  const double length = kFar - kNear;
  const double walked = kSpeed * 1e-9 * static_cast<double>(t_ns - origin_ns);
  const double phase = std::fmod(std::fmod(walked, 2.0 * length) + 2.0 * length, 2.0 * length);
  return kNear + (phase <= length ? phase : 2.0 * length - phase);
}
}  // namespace walk

TEST_F(EmulatedLidarFixture, PublishedTrackIsOnTheTruthAtThePublishedStamp) {
  using namespace walk;
  const int domain = unique_domain(57);
  const std::string robot = "it_emu_meastime_" + std::to_string(getpid());
  const std::int64_t origin_ns = mono_now_ns();
  ports[0] = start_emulator(
      Lidar::kSick, 0,
      {"--moving-target",
       std::to_string(kNear) + ",0," + std::to_string(kFar) + ",0," + std::to_string(kSpeed),
       "--moving-target-origin-ns", std::to_string(origin_ns)},
      {"--scenario", "static_only", "--mount", "0.3,0,0.2,0"});
  ASSERT_NE(ports[0], 0);
  const auto config = dir / "config.yaml";
  std::ofstream(config) << "robot_id: " << robot << "\n"
                        << "dds: {domain_id: " << domain << "}\n"
                        << "realtime: {lock_memory: false}\n"
                        << "sensors:\n"
                        << "  - name: front\n    type: sick\n    rate_hz: 15\n"
                        << "    mount: {x_m: 0.3, y_m: 0.0, z_m: 0.2, yaw_deg: 0}\n"
                        << "    sick: {host: 127.0.0.1, port: " << ports[0]
                        << ", max_beams: 811, reconnect_max_s: 0.5}\n"
                        << "robot: {mobile: false}\n"
                        << "inputs: {odometry: {enabled: false}}\n";
  daemon = std::make_unique<ChildProcess>(SAFETRACKD_PATH,
                                          std::vector<std::string>{"--config", config.string()},
                                          dds_env(), dir, "safetrackd");
  // 150 samples: about 4 s of cycles (15 Hz batches, 20 Hz fallback), over two legs of the walk.
  ChildProcess& tracks = start_echo("tracks", robot, domain, 150, 40);
  const auto code = tracks.wait_for_exit(50s);
  const std::string log = stop_daemon();
  ASSERT_TRUE(code.has_value()) << "safetrack-echo did not finish";
  ASSERT_EQ(*code, 0) << tracks.stderr_text() << log;

  // Per direction: the along-track error of the track nearest the truth, in samples at least
  // 0.8 s after a turn (the velocity has converged) and 0.15 s before the next.
  double sum[2] = {0.0, 0.0};
  int n[2] = {0, 0};
  for (const json& s : json_lines(tracks.stdout_text())) {
    const std::int64_t at = stamp(s);
    const double since_origin = 1e-9 * static_cast<double>(at - origin_ns);
    const double in_leg = std::fmod(since_origin, kLegS);
    if (in_leg < 0.8 || in_leg > kLegS - 0.15) continue;
    const int leg = static_cast<int>(std::fmod(since_origin, 2.0 * kLegS) / kLegS);  // 0: away
    const double truth_x = kMountX + target_x(origin_ns, at);
    const json* best = nullptr;
    double best_d = 0.5;  // a track farther than this is not the target's
    for (const json& t : s.at("tracks")) {
      const double d = std::hypot(t.at("x_m").get<double>() - truth_x, t.at("y_m").get<double>());
      if (d < best_d) {
        best_d = d;
        best = &t;
      }
    }
    if (best == nullptr || best->at("state") == "tentative") continue;
    sum[leg] += best->at("x_m").get<double>() - truth_x;
    ++n[leg];
  }
  ASSERT_GE(n[0], 10) << "too few samples walking away";
  ASSERT_GE(n[1], 10) << "too few samples walking back";
  const double away = sum[0] / n[0];
  const double back = sum[1] / n[1];
  const double lag_share_m = 0.5 * (back - away);  // speed x lag
  std::printf("mean along-track error: away %.3f m (%d), back %.3f m (%d); lag share %.3f m\n",
              away, n[0], back, n[1], lag_share_m);
  // At 1.5 m/s, 0.08 m is a lag of 53 ms. What remains with the defaults is about 35 ms: the
  // update at a scan's stamp fuses that scan with the one before (aggregate_scans 2, 67 ms
  // earlier at 15 Hz), whose centroid lies half-way between. Fusing each scan at the cycle's
  // time, as before, lagged about 0.1 s.
  EXPECT_LT(std::abs(lag_share_m), 0.08);
}

}  // namespace
}  // namespace safetrack
