// A Kinect depth camera in the real daemon, end to end: safetrack-fakenect-record renders a scene
// (a box in front of the camera, the robot's arm in its view) into a fakenect recording, a real
// safetrackd replays it through fakenect (in the daemon with LD_LIBRARY_PATH, or in the
// driver's pump process), and a real safetrack-echo reads the tracks over DDS on loopback.
// Checked: the box is tracked with the camera's bit in sensor_mask, and no track covers the arm
// (the self-filter works in the pipeline); without the robot model the arm is tracked (so the
// check can fail).
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "child_process.hpp"
#include "safetrack/robot_model/urdf_loader.hpp"

namespace safetrack {
namespace {

using namespace std::chrono_literals;
using test::ChildProcess;

constexpr double kBoxX = 1.5;
constexpr double kBoxY = 0.1;

int unique_domain(int test_index) {
  return 100 + (getpid() * 11 + 50 + test_index) % 120;
}

/// Bounding rectangle (base frame x, y) of the arm's links at the home pose, grown by 0.1 m.
struct Rect {
  double x0, y0, x1, y1;
  bool contains(double x, double y) const { return x >= x0 && x <= x1 && y >= y0 && y <= y1; }
};
Rect arm_region() {
  auto model = robot::load_urdf_file(SAFETRACK_DEMO_URDF);
  if (!model) throw std::runtime_error(model.error());
  std::vector<Eigen::Isometry3d> poses(model->link_count());
  model->forward_kinematics(model->zero_positions(), poses);
  Rect r{1e9, 1e9, -1e9, -1e9};
  for (std::size_t i = 0; i < model->link_count(); ++i) {
    const std::string& name = model->links()[i].name;
    if (name.rfind("arm_", 0) != 0 && name.rfind("gripper", 0) != 0) continue;
    const Eigen::Vector3d p = poses[i].translation();
    r = Rect{std::min(r.x0, p.x()), std::min(r.y0, p.y()), std::max(r.x1, p.x()),
             std::max(r.y1, p.y())};
  }
  return Rect{r.x0 - 0.1, r.y0 - 0.1, r.x1 + 0.1, r.y1 + 0.1};
}

struct KinectFixture : ::testing::Test {
  KinectFixture() : dir(test::make_temp_dir("safetrack-kinect-it")) {}
  ~KinectFixture() override { std::filesystem::remove_all(dir); }

  /// One kinect behind the robot, 1.3 m up, looking forward and 30 deg down over the arm.
  std::filesystem::path write_config(const std::string& name, const std::string& robot, int domain,
                                     bool urdf, const std::string& replay_path,
                                     const std::string& pump = "",
                                     const std::string& process = "in_daemon") {
    const auto path = dir / name;
    std::ofstream(path) << "robot_id: " << robot << "\n"
                        << "urdf: \"" << (urdf ? SAFETRACK_DEMO_URDF : "") << "\"\n"
                        << "dds: {domain_id: " << domain << "}\n"
                        << "realtime: {lock_memory: false}\n"
                        << "fusion: {rate_hz: 20, watchdog_stall_ms: 300}\n"
                        << "sensors:\n"
                        << "  - name: front_cam\n    type: kinect\n    rate_hz: 10\n"
                        << "    deadline_ms: 500\n"
                        << "    process: " << process << "\n"
                        << "    mount: {x_m: -0.7, y_m: 0, z_m: 1.3, yaw_deg: 0}\n"
                        << "    kinect:\n      pitch_deg: 30\n"
                        << "      replay_path: \"" << replay_path << "\"\n"
                        << (pump.empty() ? "" : "      pump: \"" + pump + "\"\n")
                        << "robot: {mobile: false}\n"
                        << "inputs: {odometry: {enabled: false}}\n";
    return path;
  }

  /// Renders the recording into `replay`: 6 s of frames at 10 Hz, longer than a test reads
  /// (Debian's fakenect does not loop: at the end the driver reopens it, or the pump restarts it).
  /// `noise` "0": every frame the same, as from a hung camera.
  void record(const std::filesystem::path& replay, const std::string& noise = "") {
    const auto cfg = write_config("record.yaml", "rec", 0, true, replay.string());
    std::vector<std::string> args{
        "--config",  cfg.string(),
        "--seconds", "6",
        "--box",     std::to_string(kBoxX) + "," + std::to_string(kBoxY) + ",0.3,0.4,0.4,0.6"};
    if (!noise.empty()) args.insert(args.end(), {"--noise", noise});
    ChildProcess rec(FAKENECT_RECORD_PATH, args, {}, dir, "record");
    const auto code = rec.wait_for_exit(60s);
    ASSERT_TRUE(code.has_value()) << "safetrack-fakenect-record did not finish";
    ASSERT_EQ(*code, 0) << rec.stderr_text();
    ASSERT_TRUE(std::filesystem::exists(replay / "INDEX.txt"));
  }

  std::map<std::string, std::string> env(const std::filesystem::path& fakenect_path) const {
    std::map<std::string, std::string> e{
        {"CYCLONEDDS_URI", std::string("file://") + CYCLONEDDS_LOOPBACK_CONFIG}};
    if (!fakenect_path.empty()) {
      e["LD_LIBRARY_PATH"] = FAKENECT_LIBRARY_DIR;
      e["FAKENECT_PATH"] = fakenect_path.string();
    }
    return e;
  }

  struct Seen {
    int samples{0};
    int with_box{0};      ///< samples with a confirmed track at the box
    int with_box_bit{0};  ///< ... whose sensor_mask has the camera's bit (its cycles)
    int other_bits{0};    ///< tracks with a bit of a sensor that is not configured
    int with_arm{0};      ///< samples with any track covering the arm region
    std::string example;  ///< one offending track, for messages
  };

  /// Runs the daemon, reads 40 track samples (after the first 20, while tracks confirm).
  Seen run(const std::filesystem::path& config, const std::string& robot, int domain,
           const std::filesystem::path& fakenect_path) {
    Seen seen;
    ChildProcess daemon(SAFETRACKD_PATH, {"--config", config.string()}, env(fakenect_path), dir,
                        "safetrackd-" + robot);
    ChildProcess echo(SAFETRACK_ECHO_PATH,
                      {"--topic", "tracks", "--robot-id", robot, "--domain", std::to_string(domain),
                       "--count", "60", "--timeout-s", "40"},
                      env({}), dir, "echo-" + robot);
    const auto echo_exit = echo.wait_for_exit(50s);
    daemon.send_signal(SIGTERM);
    const auto daemon_exit = daemon.wait_for_exit(10s);
    EXPECT_TRUE(echo_exit.has_value()) << "safetrack-echo did not finish";
    EXPECT_TRUE(daemon_exit.has_value()) << "safetrackd did not stop";
    EXPECT_EQ(daemon_exit.value_or(-1), 0) << daemon.stderr_text();
    const Rect arm = arm_region();
    std::istringstream in(echo.stdout_text());
    int index = 0;
    for (std::string line; std::getline(in, line);) {
      if (line.empty() || index++ < 20) continue;
      const auto s = nlohmann::json::parse(line);
      ++seen.samples;
      const double cell = s.at("cell_size_m").get<double>();
      const double ox = s.at("grid_origin_x_m").get<double>();
      const double oy = s.at("grid_origin_y_m").get<double>();
      bool box = false;
      bool box_bit = false;
      bool on_arm = false;
      for (const auto& t : s.at("tracks")) {
        const double x = t.at("x_m").get<double>();
        const double y = t.at("y_m").get<double>();
        const auto mask = t.at("sensor_mask").get<std::uint32_t>();
        if (t.at("state") == "confirmed" && std::hypot(x - kBoxX, y - kBoxY) < 0.4) {
          box = true;
          box_bit = box_bit || (mask & 1U) != 0;
        }
        if ((mask & ~1U) != 0) ++seen.other_bits;
        bool covers = arm.contains(x, y);
        for (const auto& c : t.at("footprint")) {
          covers = covers || arm.contains(ox + (c[0].get<double>() + 0.5) * cell,
                                          oy + (c[1].get<double>() + 0.5) * cell);
        }
        if (covers) {
          on_arm = true;
          if (seen.example.empty()) seen.example = t.dump();
        }
      }
      seen.with_box += box ? 1 : 0;
      seen.with_box_bit += box_bit ? 1 : 0;
      seen.with_arm += on_arm ? 1 : 0;
    }
    std::printf(
        "%s: %d samples, box tracked in %d (camera bit set in %d), a track on the arm in "
        "%d\n",
        robot.c_str(), seen.samples, seen.with_box, seen.with_box_bit, seen.with_arm);
    return seen;
  }

  std::filesystem::path dir;
};

/// The box is tracked in (nearly) every sample; the camera, the only sensor, measured it in the
/// cycles that fused one of its frames (it runs at 10 Hz, the fusion at 20 Hz).
void expect_box_tracked(const KinectFixture::Seen& seen) {
  EXPECT_GE(seen.with_box, 36) << "the box is not tracked from the camera";
  EXPECT_GT(seen.with_box_bit, 5) << "the box track never names the camera in sensor_mask";
  EXPECT_EQ(seen.other_bits, 0);
}

// The camera in the daemon's sensor thread, libfreenect replaced by fakenect's through
// LD_LIBRARY_PATH (one camera: fakenect serves one recording per process).
TEST_F(KinectFixture, ReplayInDaemonTracksBoxNotArm) {
  const auto replay = dir / "replay";
  ASSERT_NO_FATAL_FAILURE(record(replay));
  const int domain = unique_domain(1);
  const std::string robot = "it_kinect_" + std::to_string(getpid());
  const auto cfg = write_config("daemon.yaml", robot, domain, true, "");
  const Seen seen = run(cfg, robot, domain, replay);
  ASSERT_EQ(seen.samples, 40);
  expect_box_tracked(seen);
  EXPECT_EQ(seen.with_arm, 0) << "a track covers the arm: " << seen.example;
}

// The camera replayed by the driver's pump process (kinect.replay_path), as the two-camera demo
// does: same result.
TEST_F(KinectFixture, ReplayThroughPumpTracksBoxNotArm) {
  const auto replay = dir / "replay";
  ASSERT_NO_FATAL_FAILURE(record(replay));
  const int domain = unique_domain(2);
  const std::string robot = "it_kinect_pump_" + std::to_string(getpid());
  const auto cfg =
      write_config("daemon.yaml", robot, domain, true, replay.string(), KINECT_PUMP_PATH);
  const Seen seen = run(cfg, robot, domain, {});
  ASSERT_EQ(seen.samples, 40);
  expect_box_tracked(seen);
  EXPECT_EQ(seen.with_arm, 0) << "a track covers the arm: " << seen.example;
}

// The camera as its own process (process: separate): safetrack-driver re-executes itself with
// fakenect's libfreenect, replays the recording and writes the frames' points into its ring, no
// pump and no pipe; the daemon only attaches to the ring. Same result.
TEST_F(KinectFixture, ReplayInDriverProcessTracksBoxNotArm) {
  const auto replay = dir / "replay";
  ASSERT_NO_FATAL_FAILURE(record(replay));
  const int domain = unique_domain(5);
  const std::string robot = "it_kinect_driver_" + std::to_string(getpid());
  const auto cfg = write_config("daemon.yaml", robot, domain, true, replay.string(),
                                "/nonexistent/pump", "separate");
  ChildProcess driver(SAFETRACK_DRIVER_PATH, {"--config", cfg.string(), "--sensor", "front_cam"},
                      env({}), dir, "driver");
  const Seen seen = run(cfg, robot, domain, {});
  ASSERT_EQ(seen.samples, 40);
  expect_box_tracked(seen);
  EXPECT_EQ(seen.with_arm, 0) << "a track covers the arm: " << seen.example;
  EXPECT_TRUE(driver.running()) << driver.stderr_text();
  driver.send_signal(SIGTERM);
  EXPECT_EQ(driver.wait_for_exit(10s), std::optional<int>(0)) << driver.stderr_text();
  EXPECT_EQ(driver.stdout_text().find("pump"), std::string::npos) << driver.stdout_text();
}

// Without the robot model nothing is self-filtered: the arm the camera sees becomes a track.
// (Shows the previous tests' arm check detects a missing self-filter.)
TEST_F(KinectFixture, WithoutUrdfTheArmIsTracked) {
  const auto replay = dir / "replay";
  ASSERT_NO_FATAL_FAILURE(record(replay));
  const int domain = unique_domain(3);
  const std::string robot = "it_kinect_nourdf_" + std::to_string(getpid());
  const auto cfg = write_config("daemon.yaml", robot, domain, false, "");
  const Seen seen = run(cfg, robot, domain, replay);
  ASSERT_EQ(seen.samples, 40);
  expect_box_tracked(seen);
  EXPECT_GT(seen.with_arm, 30) << "the unfiltered arm is not tracked";
}

// A hung camera repeats its last frame: the repeats are counted and named in health, no batch
// is made of them, so the camera goes stale within its deadline and the output fails safe.
TEST_F(KinectFixture, StuckFramesAreNamedAndTheCameraGoesStale) {
  const auto replay = dir / "replay";
  ASSERT_NO_FATAL_FAILURE(record(replay, "0"));
  const int domain = unique_domain(4);
  const std::string robot = "it_kinect_stuck_" + std::to_string(getpid());
  const auto cfg = write_config("daemon.yaml", robot, domain, true, "");
  ChildProcess daemon(SAFETRACKD_PATH, {"--config", cfg.string()}, env(replay), dir,
                      "safetrackd-" + robot);
  ChildProcess echo(SAFETRACK_ECHO_PATH,
                    {"--topic", "health", "--robot-id", robot, "--domain", std::to_string(domain),
                     "--count", "8", "--timeout-s", "40"},
                    env({}), dir, "echo-" + robot);
  ASSERT_TRUE(echo.wait_for_exit(50s).has_value());
  daemon.send_signal(SIGTERM);
  ASSERT_TRUE(daemon.wait_for_exit(10s).has_value());
  std::istringstream in(echo.stdout_text());
  std::vector<nlohmann::json> samples;
  for (std::string line; std::getline(in, line);) {
    if (!line.empty()) samples.push_back(nlohmann::json::parse(line));
  }
  ASSERT_EQ(samples.size(), 8U) << echo.stderr_text();
  const auto& last = samples.back();
  EXPECT_NE(last.at("messages").dump().find("stuck (hung camera?)"), std::string::npos)
      << last.dump();
  EXPECT_EQ(last.at("state"), "fault") << last.dump();
  EXPECT_EQ(last.at("sensors").at(0).at("state"), "stale") << last.dump();
  EXPECT_GT(last.at("sensors").at(0).at("malformed").get<std::uint64_t>(), 0U) << last.dump();
}

}  // namespace
}  // namespace safetrack
