// The start-up calibration check, as a process: a depth camera with
// kinect.calibration.required makes safetrackd refuse to start (exit 2, for --check-config and for
// a normal start) unless its calibration.report is an accepted safetrack-calibrate report for
// this camera whose mount equals the config's (BRIEF: the report format). Every refusal with a
// real report file written here, the key and the reason named; an accepted, matching report
// starts; without `required` a missing report is no error.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "child_process.hpp"

namespace safetrack {
namespace {

using namespace std::chrono_literals;
using test::ChildProcess;

/// A report as safetrack-calibrate writes it; the mount of `rear_cam` in kConfigMount.
std::string report(const std::string& camera = "rear_cam", const std::string& result = "accepted",
                   const std::string& reason = "",
                   const std::string& mount =
                       "{x_m: -0.389, y_m: 0.2425, z_m: 0.59, yaw_deg: 150, pitch_deg: 12.5}") {
  return "safetrack_calibration_report: 1\ncamera: " + camera + "\nresult: " + result +
         "\nreason: \"" + reason + "\"\nmount: " + mount +
         "\nmetrics: {rms_m: 0.006, fitness: 0.93, robot_pixels_left_before: 5400, "
         "robot_pixels_left_after: 120}\n";
}

class CalibrationStartup : public ::testing::Test {
 protected:
  CalibrationStartup() : dir_(test::make_temp_dir("safetrack-calib-start")) {}
  ~CalibrationStartup() override {
    std::error_code ec;
    std::filesystem::permissions(dir_ / "locked.yaml", std::filesystem::perms::owner_all, ec);
    std::filesystem::remove_all(dir_);
  }

  /// A config with one depth camera `rear_cam`; `calibration` is its calibration block.
  std::filesystem::path write_config(const std::string& calibration) {
    const auto path = dir_ / "daemon.yaml";
    std::ofstream(path) << "robot_id: calib_start\n"
                        << "urdf: \"" << SAFETRACK_DEMO_URDF << "\"\n"
                        << "realtime: {lock_memory: false}\n"
                        << "sensors:\n"
                        << "  - name: rear_cam\n    type: kinect\n    rate_hz: 10\n"
                        << "    deadline_ms: 500\n"
                        << "    mount: {x_m: -0.389, y_m: 0.2425, z_m: 0.59, yaw_deg: 150}\n"
                        << "    kinect:\n      pitch_deg: 12.5\n"
                        << "      calibration: " << calibration << "\n"
                        << "robot: {mobile: false}\n"
                        << "inputs: {odometry: {enabled: false}}\n";
    return path;
  }

  std::filesystem::path write_file(const std::string& name, const std::string& text) {
    const auto path = dir_ / name;
    std::ofstream(path) << text;
    return path;
  }

  /// safetrackd --check-config on `config`: exit code and stderr.
  std::pair<std::optional<int>, std::string> check(const std::filesystem::path& config) {
    ChildProcess p(SAFETRACKD_PATH, {"--check-config", "--config", config.string()}, {}, dir_,
                   "check");
    const auto code = p.wait_for_exit(30s);
    return {code, p.stderr_text() + p.stdout_text()};
  }

  /// Expects exit 2 naming the key and `reason`.
  void expect_refused(const std::string& calibration, const std::string& reason) {
    const auto [code, out] = check(write_config(calibration));
    EXPECT_EQ(code, std::optional<int>(2)) << out;
    EXPECT_NE(out.find("sensors[0].kinect.calibration.report"), std::string::npos) << out;
    EXPECT_NE(out.find(reason), std::string::npos) << "expected \"" << reason << "\" in " << out;
  }

  std::filesystem::path dir_;
};

TEST_F(CalibrationStartup, AcceptedReportForThisMountStarts) {
  write_file("good.yaml", report());
  const auto [code, out] = check(write_config("{required: true, report: good.yaml}"));
  EXPECT_EQ(code, std::optional<int>(0)) << out;
}

TEST_F(CalibrationStartup, NotRequiredIgnoresAMissingReport) {
  const auto [code, out] = check(write_config("{required: false, report: missing.yaml}"));
  EXPECT_EQ(code, std::optional<int>(0)) << out;
}

TEST_F(CalibrationStartup, MissingReportIsRefused) {
  expect_refused("{required: true, report: missing.yaml}", "missing.yaml' not found");
  expect_refused("{required: true}", "calibration.required is true but no report is named");
}

TEST_F(CalibrationStartup, UnreadableReportIsRefused) {
  std::filesystem::create_directory(dir_ / "a_folder.yaml");
  expect_refused("{required: true, report: a_folder.yaml}", "cannot be read");
  if (geteuid() != 0) {  // root reads a file without permissions
    const auto locked = write_file("locked.yaml", report());
    std::filesystem::permissions(locked, std::filesystem::perms::none);
    expect_refused("{required: true, report: locked.yaml}", "cannot be read");
  }
  write_file("garbage.yaml", "safetrack_calibration_report: [1\n");
  expect_refused("{required: true, report: garbage.yaml}", "is not YAML");
  write_file("other_format.yaml", "camera: rear_cam\nresult: accepted\n");
  expect_refused("{required: true, report: other_format.yaml}",
                 "is not a safetrack calibration report");
}

TEST_F(CalibrationStartup, RefusedReportIsRefusedWithItsReason) {
  write_file("refused.yaml", report("rear_cam", "refused", "leave-one-out spread 9.1 mm > 5 mm"));
  expect_refused(
      "{required: true, report: refused.yaml}",
      "result is 'refused', not 'accepted' (reason: leave-one-out spread 9.1 mm > 5 mm)");
}

TEST_F(CalibrationStartup, ReportForAnotherCameraIsRefused) {
  write_file("other.yaml", report("front_cam"));
  expect_refused("{required: true, report: other.yaml}",
                 "is for camera 'front_cam', not 'rear_cam'");
}

TEST_F(CalibrationStartup, ReportWhoseMountDiffersIsRefused) {
  write_file("x.yaml",
             report("rear_cam", "accepted", "",
                    "{x_m: -0.369, y_m: 0.2425, z_m: 0.59, yaw_deg: 150, pitch_deg: 12.5}"));
  expect_refused("{required: true, report: x.yaml}",
                 "mount.x_m is -0.369 in the report but -0.389");
  write_file("pitch.yaml",
             report("rear_cam", "accepted", "",
                    "{x_m: -0.389, y_m: 0.2425, z_m: 0.59, yaw_deg: 150, pitch_deg: 14.5}"));
  expect_refused("{required: true, report: pitch.yaml}", "mount.pitch_deg is 14.5 in the report");
  write_file("nokey.yaml",
             report("rear_cam", "accepted", "", "{x_m: -0.389, y_m: 0.2425, z_m: 0.59}"));
  expect_refused("{required: true, report: nokey.yaml}", "mount.yaw_deg is missing");
  write_file("extra.yaml", report("rear_cam", "accepted", "",
                                  "{x_m: -0.389, y_m: 0.2425, z_m: 0.59, yaw_deg: 150, "
                                  "pitch_deg: 12.5, roll_deg: 1.0}"));
  expect_refused("{required: true, report: extra.yaml}",
                 "mount.roll_deg is not a key of the config's mount");
  write_file("nomount.yaml",
             "safetrack_calibration_report: 1\ncamera: rear_cam\nresult: "
             "accepted\nreason: \"\"\n");
  expect_refused("{required: true, report: nomount.yaml}", "has no mount");
}

// A normal start refuses the same way (before any thread or camera is started).
TEST_F(CalibrationStartup, NormalStartIsRefusedToo) {
  write_file("other.yaml", report("front_cam"));
  const auto config = write_config("{required: true, report: other.yaml}");
  ChildProcess p(SAFETRACKD_PATH, {"--config", config.string()}, {}, dir_, "start");
  EXPECT_EQ(p.wait_for_exit(30s), std::optional<int>(2)) << p.stderr_text();
  EXPECT_NE(p.stderr_text().find("is for camera 'front_cam'"), std::string::npos)
      << p.stderr_text();
}

}  // namespace
}  // namespace safetrack
