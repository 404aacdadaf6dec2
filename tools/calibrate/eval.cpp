// safetrack-calibration-eval [--config FILE] [--camera NAME] [--trials N] [--seed S]
//
// The accuracy and timing table of docs/CALIBRATION.md: for N seeded trials, a simulated
// session of the config's camera (true mount = the config's; depth renderer with Kinect-like
// noise, a new draw per trial and frame) and an initial guess off by up to --max-m / --max-deg
// (uniform magnitudes, random direction and axis); each variant (GICP or ICP, 5 poses or the
// first one) calibrates from the same guess and frames. Prints, per variant: accepted trials,
// median and worst error against the true mount (mm, deg), median and worst computation time
// (process CPU seconds of calibrate(), on one core: the program is single-threaded), and the
// robot pixels left by the self-filter at the validation poses (median over trials) with the
// initial guess, the result and the true mount. Simulated robot only, like safetrack-calibrate.
// One pose cannot have the leave-one-pose-out check (safetrack-calibrate refuses it); here its
// acceptance counts the other checks only.
#include <CLI/CLI.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "camera_setup.hpp"
#include "safetrack/calibration/calibration.hpp"
#include "safetrack/calibration/sim_session.hpp"
#include "safetrack/robot_model/urdf_loader.hpp"

namespace {

using namespace safetrack;
using namespace safetrack::calibration;

struct Variant {
  std::string name;
  Registration method;
  std::size_t poses;
  std::vector<double> error_mm, error_deg, seconds, left_initial, left_result, left_true;
  int accepted{0};
};

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

double worst(const std::vector<double>& v) {
  return v.empty() ? 0.0 : *std::max_element(v.begin(), v.end());
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "safetrack-calibration-eval: accuracy and timing of the arm-target calibration on "
      "the simulated robot (ICP vs GICP, 1 vs 5 poses)"};
  std::string config_path = "config/sim-depth.yaml";
  std::string camera = "rear_left_cam";
  int trials = 20;
  std::uint32_t seed = 1;
  double max_m = 0.10;
  double max_deg = 10.0;
  bool verbose = false;
  double padding_m = -1.0;
  app.add_option("--config", config_path, "daemon config with the depth camera")
      ->capture_default_str();
  app.add_option("--camera", camera, "the sensor evaluated")->capture_default_str();
  app.add_option("--trials", trials, "seeded trials")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  app.add_option("--seed", seed, "first trial's seed")->capture_default_str();
  app.add_option("--max-m", max_m, "initial guess error up to this [m]")->capture_default_str();
  app.add_option("--max-deg", max_deg, "... and up to this [deg]")->capture_default_str();
  app.add_flag("--verbose", verbose, "one line per trial and variant");
  app.add_option("--padding-m", padding_m,
                 "self-filter padding for the pixels-left metric (default: the config's) [m]")
      ->check(CLI::Range(0.0, 0.5));
  CLI11_PARSE(app, argc, argv);

  auto subjects = tools::calibrate::load_subjects(config_path, camera);
  if (!subjects) {
    std::fprintf(stderr, "safetrack-calibration-eval: %s\n", subjects.error().c_str());
    return 1;
  }
  const robot::RobotModel* model = &subjects->model;
  const auto* cameras = &subjects->cameras;
  const tools::calibrate::ConfigCamera& c = cameras->front();
  const SimCamera& cam = c.sim;
  depth::SelfFilterParams filter = c.filter;
  if (padding_m >= 0.0) filter.padding_m = padding_m;
  const std::vector<NamedPose> poses = demo_poses(cam.frame, false);
  const std::vector<NamedPose> validation = demo_poses(cam.frame, true);
  std::vector<Variant> variants{{"GICP, 5 poses", Registration::kGicp, 5, {}, {}, {}, {}, {}, {}},
                                {"ICP, 5 poses", Registration::kIcp, 5, {}, {}, {}, {}, {}, {}},
                                {"GICP, 1 pose", Registration::kGicp, 1, {}, {}, {}, {}, {}, {}},
                                {"ICP, 1 pose", Registration::kIcp, 1, {}, {}, {}, {}, {}, {}}};
  for (int t = 0; t < trials; ++t) {
    const std::uint32_t s = seed + static_cast<std::uint32_t>(t);
    SimSessionOptions session;
    session.seed = s;
    const Eigen::Isometry3d initial =
        perturbed_mount(cam.mount_T_camera_true, s * 7U + 3U, max_m, max_deg, /*up_to=*/true);
    auto views = simulate_views(*model, cam, poses, session);
    if (!views) {
      std::fprintf(stderr, "%s\n", views.error().c_str());
      return 1;
    }
    for (Variant& v : variants) {
      CalibrationParams params;
      params.method = v.method;
      params.require_leave_one_out = v.poses >= 3;  // one pose: judged by the other checks only
      CalibrationProblem problem;
      problem.model = &*model;
      problem.intrinsics = cam.intrinsics;
      problem.mount_link = cam.frame.mount_link;
      problem.mount_T_camera_initial = initial;
      const std::span<const CalibrationView> used(views->data(), std::min(v.poses, views->size()));
      const CalibrationResult r = calibrate(problem, used, params);
      const PoseError e = pose_error(cam.mount_T_camera_true, r.mount_T_camera);
      auto left = validation_pixels_left(*model, cam, validation,
                                         {initial, r.mount_T_camera, cam.mount_T_camera_true},
                                         filter, session);
      if (!left) {
        std::fprintf(stderr, "%s\n", left.error().c_str());
        return 1;
      }
      v.accepted += r.accepted ? 1 : 0;
      v.error_mm.push_back(e.translation_m * 1000.0);
      v.error_deg.push_back(e.rotation_rad * 180.0 / M_PI);
      v.seconds.push_back(r.seconds);
      v.left_initial.push_back(static_cast<double>((*left)[0]));
      v.left_result.push_back(static_cast<double>((*left)[1]));
      v.left_true.push_back(static_cast<double>((*left)[2]));
      if (verbose) {
        const PoseError e0 = pose_error(cam.mount_T_camera_true, initial);
        std::printf("trial %d %-14s initial %.1f mm %.2f deg -> %.2f mm %.3f deg, %.2f s, %s%s\n",
                    t, v.name.c_str(), e0.translation_m * 1000, e0.rotation_rad * 180 / M_PI,
                    e.translation_m * 1000, e.rotation_rad * 180 / M_PI, r.seconds,
                    r.accepted ? "accepted" : "refused: ", r.reason.c_str());
        std::fflush(stdout);
      }
    }
  }
  std::printf(
      "camera %s, %d trials, initial error up to %.0f mm / %.0f deg, %zu validation poses\n\n",
      c.name.c_str(), trials, max_m * 1000, max_deg, validation.size());
  std::printf(
      "| variant | accepted | error median mm | worst mm | median deg | worst deg | CPU s median | "
      "worst | pixels left: initial | calibrated | true mount |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (const Variant& v : variants) {
    std::printf("| %s | %d/%d | %.2f | %.2f | %.3f | %.3f | %.2f | %.2f | %.0f | %.0f | %.0f |\n",
                v.name.c_str(), v.accepted, trials, median(v.error_mm), worst(v.error_mm),
                median(v.error_deg), worst(v.error_deg), median(v.seconds), worst(v.seconds),
                median(v.left_initial), median(v.left_result), median(v.left_true));
  }
  return 0;
}
