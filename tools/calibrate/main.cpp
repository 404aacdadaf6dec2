// safetrack-calibrate --config FILE [--camera NAME] [--out DIR] ...
//
// Extrinsic calibration of the config's depth cameras (type kinect) with the robot's own arm as
// the target (drivers/calibration, docs/CALIBRATION.md). For each camera: the arm is moved
// through the calibration poses, at each pose several depth frames are taken and their
// per-pixel temporal median kept; the model's visible surface at the measured joints is
// registered to them (GICP by default), starting from the initial guess; the result is judged
// (refusals) and the paper's metric, robot pixels left by the self-filter at other arm poses, is
// measured before and after. Writes DIR/<camera>.report.yaml (the format the daemon's start-up
// check reads) and, only when accepted, DIR/<camera>.fragment.yaml (the config's mount and
// kinect.pitch_deg, and the URDF optical joint relative to the camera's pan/tilt link).
//
// THIS VERSION RUNS ON THE SIMULATED ROBOT ONLY: the arm is the simulated robot's (its joints
// are set, not commanded over DDS) and the frames come from the depth renderer with its
// Kinect-like noise (not through the Kinect driver or a fakenect replay). The config's mount is
// the simulator's true mount; the initial guess is it perturbed by --perturb-m / --perturb-deg.
//
// Exit: 0 every camera accepted, 3 a calibration was refused (its report says why), 1 bad input.
#include <CLI/CLI.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "camera_setup.hpp"
#include "safetrack/calibration/calibration.hpp"
#include "safetrack/calibration/sim_session.hpp"
#include "safetrack/robot_model/urdf_loader.hpp"

namespace {

using namespace safetrack;
using namespace safetrack::calibration;
namespace fs = std::filesystem;

constexpr double kRad2Deg = 180.0 / M_PI;

std::string fixed(double v, int digits = 6) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v == 0.0 ? 0.0 : v);  // no "-0.000000"
  return buf;
}

/// The config's mount form at the home pose: exactly what the daemon's check compares.
std::string mount_line(const MountPose& m) {
  return "{x_m: " + fixed(m.x_m) + ", y_m: " + fixed(m.y_m) + ", z_m: " + fixed(m.z_m) +
         ", yaw_deg: " + fixed(m.yaw_deg) + ", pitch_deg: " + fixed(m.pitch_deg) + "}";
}

std::string axes_line(const AxisValues& v) {
  return "{x_m: " + fixed(v[0]) + ", y_m: " + fixed(v[1]) + ", z_m: " + fixed(v[2]) +
         ", rx_deg: " + fixed(v[3] * kRad2Deg, 4) + ", ry_deg: " + fixed(v[4] * kRad2Deg, 4) +
         ", rz_deg: " + fixed(v[5] * kRad2Deg, 4) + "}";
}

std::string quoted(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

/// URDF rpy (R = Rz(yaw) Ry(pitch) Rx(roll)) of a rotation.
Eigen::Vector3d urdf_rpy(const Eigen::Matrix3d& r) {
  return {std::atan2(r(2, 1), r(2, 2)), std::asin(std::clamp(-r(2, 0), -1.0, 1.0)),
          std::atan2(r(1, 0), r(0, 0))};
}

struct Outcome {
  CalibrationResult result;
  MountPose home_mount;                  ///< the result at the home pose, config form
  std::vector<std::size_t> pixels_left;  ///< initial, calibrated, true mount
  PoseError error_vs_truth;
};

void write_report(const fs::path& file, const std::string& camera, const Outcome& o,
                  const CalibrationParams& params, std::size_t poses, int frames,
                  const std::string& mount_link) {
  const CalibrationResult& r = o.result;
  std::ofstream out(file);
  out << "# safetrack-calibrate report (simulated robot: depth renderer, arm set directly)\n"
      << "safetrack_calibration_report: 1\n"
      << "camera: " << quoted(camera) << "\n"
      << "result: " << (r.accepted ? "accepted" : "refused") << "\n"
      << "reason: " << quoted(r.reason) << "\n"
      << "mount: " << mount_line(o.home_mount) << "\n"
      << "metrics:\n"
      << "  method: " << (params.method == Registration::kGicp ? "gicp" : "icp") << "\n"
      << "  poses: " << poses << "\n"
      << "  frames_per_pose: " << frames << "\n"
      << "  rms_m: " << fixed(r.rms_m) << "\n"
      << "  fitness: " << fixed(r.fitness, 4) << "  # share of the visible model matched\n"
      << "  sensor_pixels: " << r.sensor_pixels << "  # within the last radius of the model\n"
      << "  sensor_points: " << r.sensor_points << "  # ... downsampled, registered\n"
      << "  reference_points: " << r.reference_points << "\n"
      << "  conditioning: " << fixed(r.conditioning, 5) << "\n"
      << "  # per-axis uncertainty, camera optical frame (x right, y down, z viewing axis)\n"
      << "  uncertainty_leave_one_pose_out: "
      << (r.have_leave_one_out ? axes_line(r.loo_spread) : std::string("null")) << "\n"
      << "  uncertainty_hessian_sigma: " << axes_line(r.hessian_sigma) << "\n"
      << "  pose_diversity_m: " << fixed(r.pose_diversity_m, 4) << "\n"
      << "  robot_pixels_left_before: " << o.pixels_left[0]
      << "  # validation poses, initial guess\n"
      << "  robot_pixels_left_after: " << o.pixels_left[1] << "\n"
      << "  robot_pixels_left_true_mount: " << o.pixels_left[2] << "\n"
      << "  roll_deg_not_in_config: " << fixed(o.home_mount.roll_deg, 4) << "\n"
      << "  error_vs_sim_truth: {translation_m: " << fixed(o.error_vs_truth.translation_m)
      << ", rotation_deg: " << fixed(o.error_vs_truth.rotation_rad * kRad2Deg, 4) << "}\n"
      << "  cpu_seconds: " << fixed(r.seconds, 2) << "\n"
      << "  mount_link: " << quoted(mount_link) << "\n";
}

void write_fragment(const fs::path& file, const fs::path& report, const std::string& camera,
                    const Outcome& o, const robot::RobotModel& model, const SimCamera& cam) {
  const MountPose& m = o.home_mount;
  std::ofstream out(file);
  out << "# safetrack-calibrate: camera " << camera << ", accepted.\n"
      << "# Config: put these into the sensor (its mount, kinect.pitch_deg) and make the daemon\n"
      << "# check the report at start-up. The mount is the camera's pose with its pan/tilt joints\n"
      << "# at 0 (the config's form).\n"
      << "sensors:\n"
      << "  - name: " << quoted(camera) << "\n"
      << "    mount: {x_m: " << fixed(m.x_m) << ", y_m: " << fixed(m.y_m)
      << ", z_m: " << fixed(m.z_m) << ", yaw_deg: " << fixed(m.yaw_deg) << "}\n"
      << "    kinect:\n"
      << "      pitch_deg: " << fixed(m.pitch_deg) << "\n"
      << "      calibration: {required: true, report: " << quoted(report.string()) << "}\n";
  if (cam.frame.optical_link < 0) return;
  // URDF: the optical frame relative to the last link of the pan/tilt chain, valid at any pan and
  // tilt.
  const Eigen::Isometry3d& t = o.result.mount_T_camera;
  const Eigen::Vector3d rpy = urdf_rpy(t.linear());
  std::string joint = "camera_optical_joint";
  for (std::size_t j = 0; j < model.joint_count(); ++j) {
    if (model.joint_child(j) == static_cast<std::size_t>(cam.frame.optical_link)) {
      joint = model.joints()[j].name;
    }
  }
  out << "# URDF, relative to " << cam.frame.mount_link_name
      << " (the last joint of the camera's pan/tilt chain):\n"
      << "#   <joint name=\"" << joint << "\" type=\"fixed\">\n"
      << "#     <parent link=\"" << cam.frame.mount_link_name << "\"/><child link=\""
      << cam.frame.optical_link_name << "\"/>\n"
      << "#     <origin xyz=\"" << fixed(t.translation().x()) << " " << fixed(t.translation().y())
      << " " << fixed(t.translation().z()) << "\" rpy=\"" << fixed(rpy.x()) << " " << fixed(rpy.y())
      << " " << fixed(rpy.z()) << "\"/>\n"
      << "#   </joint>\n";
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "safetrack-calibrate: extrinsic calibration of the config's depth cameras with the robot's "
      "arm as target (GICP). SIMULATED ROBOT ONLY in this version: the arm's joints are set in "
      "the simulated robot (not commanded over DDS) and the frames come from the depth renderer "
      "with Kinect-like noise (not the Kinect driver / fakenect). The config's mount is the "
      "simulator's true mount; the initial guess is it perturbed. Writes DIR/<camera>.report.yaml "
      "(read by the daemon's start-up check) and, when accepted, DIR/<camera>.fragment.yaml. "
      "Exit 0: all accepted, 3: a calibration was refused, 1: bad input."};
  std::string config_path;
  std::string camera;
  std::string out_dir = "out/calibration";
  std::string method = "gicp";
  double perturb_m = 0.10;
  double perturb_deg = 10.0;
  std::uint32_t seed = 1;
  std::size_t pose_count = 5;
  SimSessionOptions session;
  CalibrationParams params;
  app.add_option("--config", config_path, "daemon config with the depth cameras")->required();
  app.add_option("--camera", camera, "calibrate only this sensor (default: every kinect sensor)");
  app.add_option("--out", out_dir, "folder for the reports and fragments")->capture_default_str();
  app.add_option("--method", method, "gicp or icp")
      ->check(CLI::IsMember({"gicp", "icp"}))
      ->capture_default_str();
  app.add_option("--perturb-m", perturb_m, "initial guess: config mount moved this far [m]")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  app.add_option("--perturb-deg", perturb_deg, "... and turned this much [deg]")
      ->check(CLI::Range(0.0, 45.0))
      ->capture_default_str();
  app.add_option("--seed", seed, "direction of the perturbation and the depth noise")
      ->capture_default_str();
  app.add_option("--poses", pose_count, "calibration arm poses used (of the 5 demo poses)")
      ->check(CLI::Range(1, 5))
      ->capture_default_str();
  app.add_option("--frames", session.frames_per_pose, "depth frames per pose (temporal median)")
      ->check(CLI::Range(1, 100))
      ->capture_default_str();
  app.add_option("--noise", session.noise_sigma_1m, "depth noise sigma at 1 m, grows with z^2 [m]")
      ->check(CLI::Range(0.0, 0.05))
      ->capture_default_str();
  app.add_option("--max-loo-mm", params.max_loo_translation_m,
                 "refuse a leave-one-pose-out spread above this [m]")
      ->capture_default_str();
  app.add_option("--max-loo-deg", params.max_loo_rotation_deg, "... or above this [deg]")
      ->capture_default_str();
  app.add_option("--max-correction-m", params.max_correction_m,
                 "refuse a result farther than this from the initial guess [m]")
      ->capture_default_str();
  app.add_option("--max-correction-deg", params.max_correction_deg, "... or turned more [deg]")
      ->capture_default_str();
  app.add_option("--min-pixels", params.min_arm_pixels,
                 "refuse fewer depth pixels within the last radius of the arm model")
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  params.method = method == "icp" ? Registration::kIcp : Registration::kGicp;
  session.seed = seed;

  auto subjects = tools::calibrate::load_subjects(config_path, camera);
  if (!subjects) {
    std::fprintf(stderr, "safetrack-calibrate: %s\n", subjects.error().c_str());
    return 1;
  }
  const robot::RobotModel* model = &subjects->model;
  const auto* cameras = &subjects->cameras;
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec) {
    std::fprintf(stderr, "safetrack-calibrate: cannot create %s: %s\n", out_dir.c_str(),
                 ec.message().c_str());
    return 1;
  }
  bool all_accepted = true;
  std::uint32_t camera_index = 0;
  for (const auto& c : *cameras) {
    const std::string prefix = "[" + c.name + "] ";
    auto say = [&](const std::string& line) {
      std::printf("%s%s\n", prefix.c_str(), line.c_str());
      std::fflush(stdout);
    };
    const SimCamera& cam = c.sim;
    say("camera frame: " +
        (cam.frame.optical_link >= 0 ? cam.frame.optical_link_name : std::string("(none)")) +
        ", calibrated relative to " + cam.frame.mount_link_name);
    std::vector<NamedPose> poses = demo_poses(cam.frame, /*validation=*/false);
    poses.resize(std::min(poses.size(), pose_count));
    const Eigen::Isometry3d initial =
        perturbed_mount(cam.mount_T_camera_true, seed * 31U + camera_index++, perturb_m,
                        perturb_deg, /*up_to=*/false);
    auto views = simulate_views(*model, cam, poses, session, say);
    if (!views) {
      std::fprintf(stderr, "safetrack-calibrate: %s\n", views.error().c_str());
      return 1;
    }
    CalibrationProblem problem;
    problem.model = &*model;
    problem.intrinsics = cam.intrinsics;
    problem.mount_link = cam.frame.mount_link;
    problem.mount_T_camera_initial = initial;
    Outcome o;
    o.result = calibrate(problem, *views, params, say);
    auto home = model->forward_kinematics(std::span<const robot::NamedJointPosition>{});
    o.home_mount = mount_from_optical((*home)[cam.frame.mount_link] * o.result.mount_T_camera);
    o.error_vs_truth = pose_error(cam.mount_T_camera_true, o.result.mount_T_camera);
    auto left = validation_pixels_left(*model, cam, demo_poses(cam.frame, /*validation=*/true),
                                       {initial, o.result.mount_T_camera, cam.mount_T_camera_true},
                                       c.filter, session);
    if (!left) {
      std::fprintf(stderr, "safetrack-calibrate: %s\n", left.error().c_str());
      return 1;
    }
    o.pixels_left = *left;
    const fs::path report = fs::path(out_dir) / (c.name + ".report.yaml");
    const fs::path fragment = fs::path(out_dir) / (c.name + ".fragment.yaml");
    write_report(report, c.name, o, params, poses.size(), session.frames_per_pose,
                 cam.frame.mount_link_name);
    const CalibrationResult& r = o.result;
    say(std::string("result: ") + (r.accepted ? "ACCEPTED" : "REFUSED: " + r.reason));
    say("  mount (pan/tilt at 0): " + mount_line(o.home_mount) + ", roll " +
        fixed(o.home_mount.roll_deg, 3) + " deg (not in the config)");
    say("  rms " + fixed(r.rms_m * 1000, 2) + " mm, fitness " + fixed(r.fitness, 3) +
        ", conditioning " + fixed(r.conditioning, 4) + ", pose diversity " +
        fixed(r.pose_diversity_m, 3) + " m, " + fixed(r.seconds, 2) + " s CPU");
    if (r.have_leave_one_out) say("  leave-one-pose-out spread " + axes_line(r.loo_spread));
    say("  robot pixels left at " + std::to_string(demo_poses(cam.frame, true).size()) +
        " validation poses: initial guess " + std::to_string(o.pixels_left[0]) + ", calibrated " +
        std::to_string(o.pixels_left[1]) + ", true mount " + std::to_string(o.pixels_left[2]));
    say("  error against the simulator's true mount: " +
        fixed(o.error_vs_truth.translation_m * 1000, 2) + " mm, " +
        fixed(o.error_vs_truth.rotation_rad * kRad2Deg, 3) + " deg");
    say("  report: " + report.string());
    if (r.accepted) {
      write_fragment(fragment, report, c.name, o, *model, cam);
      say("  fragment: " + fragment.string());
    } else {
      fs::remove(fragment, ec);  // never leave an older fragment beside a refused report
      all_accepted = false;
    }
  }
  return all_accepted ? 0 : 3;
}
