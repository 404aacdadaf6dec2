// safetrack-calibrate end to end on config/sim-depth.yaml (simulated robot): both cameras from a
// guess 10 cm / 10 deg off are accepted, the report has the shared format (the keys the daemon's
// start-up check reads; its mount is the config's form) and its mount is within 3 mm / 0.2 deg of
// the simulator's true mount (the config's); a refused calibration writes a refused report, no
// fragment, and exits 3.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <set>
#include <string>

#include "safetrack/calibration/camera_frame.hpp"
#include "safetrack/daemon/config.hpp"

namespace {
namespace fs = std::filesystem;
using namespace safetrack;

int run(const std::string& args) {
  const std::string cmd = std::string(SAFETRACK_CALIBRATE_BIN) + " --config " +
                          SAFETRACK_SIM_DEPTH_CONFIG + " " + args + " > /dev/null";
  const int status = std::system(cmd.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

fs::path temp_dir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / (name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  return dir;
}

TEST(CalibrateTool, BothSimulatedCamerasAcceptedNearTheTrueMount) {
  const fs::path out = temp_dir("safetrack_calibrate");
  ASSERT_EQ(run("--out " + out.string()), 0);
  auto config = daemon::load_config(SAFETRACK_SIM_DEPTH_CONFIG);
  ASSERT_TRUE(config);
  int cameras = 0;
  for (const auto& s : config->sensors) {
    const auto* k = std::get_if<daemon::KinectConfig>(&s.driver);
    if (k == nullptr) continue;
    ++cameras;
    const YAML::Node r = YAML::LoadFile((out / (s.name + ".report.yaml")).string());
    EXPECT_EQ(r["safetrack_calibration_report"].as<int>(), 1);
    EXPECT_EQ(r["camera"].as<std::string>(), s.name);
    EXPECT_EQ(r["result"].as<std::string>(), "accepted");
    EXPECT_EQ(r["reason"].as<std::string>(), "");
    const YAML::Node m = r["mount"];
    std::set<std::string> keys;
    for (const auto& kv : m) keys.insert(kv.first.as<std::string>());
    EXPECT_EQ(keys, (std::set<std::string>{"x_m", "y_m", "z_m", "yaw_deg", "pitch_deg"}));
    const calibration::MountPose truth{s.mount.x_m,     s.mount.y_m,  s.mount.z_m,
                                       s.mount.yaw_deg, k->pitch_deg, 0.0};
    const calibration::MountPose got{m["x_m"].as<double>(),       m["y_m"].as<double>(),
                                     m["z_m"].as<double>(),       m["yaw_deg"].as<double>(),
                                     m["pitch_deg"].as<double>(), 0.0};
    const calibration::PoseError e = calibration::pose_error(calibration::optical_from_mount(truth),
                                                             calibration::optical_from_mount(got));
    EXPECT_LT(e.translation_m, 0.003) << s.name;
    EXPECT_LT(e.rotation_rad, 0.2 * M_PI / 180.0) << s.name;
    const YAML::Node metrics = r["metrics"];
    for (const char* key :
         {"rms_m", "fitness", "uncertainty_leave_one_pose_out", "uncertainty_hessian_sigma",
          "pose_diversity_m", "robot_pixels_left_before", "robot_pixels_left_after"}) {
      EXPECT_TRUE(metrics[key]) << key;
    }
    EXPECT_LE(metrics["robot_pixels_left_after"].as<double>(),
              0.1 * metrics["robot_pixels_left_before"].as<double>());
    // The fragment: the same mount, to paste into the config.
    const YAML::Node f = YAML::LoadFile((out / (s.name + ".fragment.yaml")).string());
    const YAML::Node fs0 = f["sensors"][0];
    EXPECT_EQ(fs0["name"].as<std::string>(), s.name);
    EXPECT_EQ(fs0["mount"]["x_m"].as<std::string>(), m["x_m"].as<std::string>());
    EXPECT_EQ(fs0["kinect"]["pitch_deg"].as<std::string>(), m["pitch_deg"].as<std::string>());
    EXPECT_TRUE(fs0["kinect"]["calibration"]["required"].as<bool>());
  }
  EXPECT_EQ(cameras, 2);
  fs::remove_all(out);
}

TEST(CalibrateTool, RefusedCalibrationIsNeverWrittenAsAFragment) {
  const fs::path out = temp_dir("safetrack_calibrate_refused");
  // A 10 cm guess error against a 2 cm bound: far from the initial guess.
  ASSERT_EQ(run("--camera rear_left_cam --max-correction-m 0.02 --out " + out.string()), 3);
  const YAML::Node r = YAML::LoadFile((out / "rear_left_cam.report.yaml").string());
  EXPECT_EQ(r["result"].as<std::string>(), "refused");
  EXPECT_NE(r["reason"].as<std::string>().find("far from the initial guess"), std::string::npos);
  EXPECT_FALSE(fs::exists(out / "rear_left_cam.fragment.yaml"));
  fs::remove_all(out);
}

TEST(CalibrateTool, BadInputIsAClearErrorNotACrash) {
  EXPECT_EQ(run("--camera no_such_camera --out /tmp"), 1);
}

}  // namespace
