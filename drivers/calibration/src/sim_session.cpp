#include "safetrack/calibration/sim_session.hpp"

#include <algorithm>
#include <random>
#include <span>

#include "safetrack/calibration/temporal_median.hpp"

namespace safetrack::calibration {
namespace {

/// The rear-left camera's poses: the camera panned to look forward-left (pan near its -90 deg
/// limit, tilts from 15 deg up to 21 deg down), the arm reaching out to the left into its view,
/// 0.6-0.7 m away, each pose showing other sides of the links (chosen from a random search for
/// >= 15,000 arm pixels at a mean depth >= 0.6 m, the arm clear of the platform); see
/// demo_poses().
const std::vector<NamedPose>& left_calibration_poses() {
  static const std::vector<NamedPose> poses{
      {{"arm_joint1", 1.6},
       {"arm_joint2", 1.85},
       {"arm_joint3", -0.46},
       {"arm_joint4", 0.66},
       {"arm_joint5", -0.11},
       {"camera_rear_left_pan_joint", -1.5},
       {"camera_rear_left_tilt_joint", 0.1}},
      {{"arm_joint1", 1.47},
       {"arm_joint2", 1.13},
       {"arm_joint3", 0.8},
       {"arm_joint4", 0.32},
       {"arm_joint5", 1.44},
       {"camera_rear_left_pan_joint", -1.56},
       {"camera_rear_left_tilt_joint", -0.26}},
      {{"arm_joint1", 1.59},
       {"arm_joint2", 1.9},
       {"arm_joint3", 0.07},
       {"arm_joint4", -0.84},
       {"arm_joint5", 0.14},
       {"camera_rear_left_pan_joint", -1.49},
       {"camera_rear_left_tilt_joint", 0.37}},
      {{"arm_joint1", 1.63},
       {"arm_joint2", 0.94},
       {"arm_joint3", 0.74},
       {"arm_joint4", 0.33},
       {"arm_joint5", -1.97},
       {"camera_rear_left_pan_joint", -1.43},
       {"camera_rear_left_tilt_joint", -0.07}},
      {{"arm_joint1", 1.38},
       {"arm_joint2", 1.79},
       {"arm_joint3", -0.42},
       {"arm_joint4", -0.98},
       {"arm_joint5", 1.56},
       {"camera_rear_left_pan_joint", -1.57},
       {"camera_rear_left_tilt_joint", 0.06}},
  };
  return poses;
}

const std::vector<NamedPose>& left_validation_poses() {
  static const std::vector<NamedPose> poses{
      {{"arm_joint1", 1.67},
       {"arm_joint2", 1.18},
       {"arm_joint3", -0.18},
       {"arm_joint4", 1.21},
       {"arm_joint5", 0.29},
       {"camera_rear_left_pan_joint", -1.57},
       {"camera_rear_left_tilt_joint", -0.16}},
      {{"arm_joint1", 1.54},
       {"arm_joint2", 1.51},
       {"arm_joint3", -0.1},
       {"arm_joint4", 0.7},
       {"arm_joint5", -0.9},
       {"camera_rear_left_pan_joint", -1.51},
       {"camera_rear_left_tilt_joint", -0.14}},
      {{"arm_joint1", 1.41},
       {"arm_joint2", 1.84},
       {"arm_joint3", 0.01},
       {"arm_joint4", -1.15},
       {"arm_joint5", 0.29},
       {"camera_rear_left_pan_joint", -1.57},
       {"camera_rear_left_tilt_joint", 0.12}},
  };
  return poses;
}

/// Mirror of a left pose through the robot's x-z plane: the camera chain becomes the right
/// one's, and the joints about vertical axes (1, 5, 6) and the pan change sign.
NamedPose mirrored(const NamedPose& left) {
  NamedPose out;
  for (const auto& [name, value] : left) {
    std::string n = name;
    double v = value;
    if (const auto at = n.find("rear_left"); at != std::string::npos)
      n.replace(at, 9, "rear_right");
    if (n == "arm_joint1" || n == "arm_joint5" || n == "arm_joint6" ||
        n.find("pan_joint") != std::string::npos) {
      v = -v;
    }
    out.emplace_back(n, v);
  }
  return out;
}

}  // namespace

SimCamera make_sim_camera(const robot::RobotModel& model, const MountPose& home_mount,
                          const depth::CameraIntrinsics& intrinsics) {
  SimCamera cam;
  cam.intrinsics = intrinsics;
  const Eigen::Isometry3d base_T_camera = optical_from_mount(home_mount);
  cam.frame = find_camera_frame(model, base_T_camera);
  auto home = model.forward_kinematics(std::span<const robot::NamedJointPosition>{});
  cam.mount_T_camera_true =
      home ? (*home)[cam.frame.mount_link].inverse() * base_T_camera : base_T_camera;
  return cam;
}

Eigen::Isometry3d perturbed_mount(const Eigen::Isometry3d& truth, std::uint32_t seed,
                                  double translation_m, double rotation_deg, bool up_to) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, 1.0);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const Eigen::Vector3d dir = Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
  const Eigen::Vector3d axis = Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
  const double t = up_to ? translation_m * unit(rng) : translation_m;
  const double r = up_to ? rotation_deg * unit(rng) : rotation_deg;
  return Eigen::Translation3d(t * dir) * truth * Eigen::AngleAxisd(r * M_PI / 180.0, axis);
}

Expected<std::vector<double>, std::string> joint_positions(const robot::RobotModel& model,
                                                           const NamedPose& pose) {
  std::vector<robot::NamedJointPosition> named;
  for (const auto& [name, value] : pose) named.push_back({name, value});
  std::vector<double> q = model.zero_positions();
  if (auto st = model.set_positions(named, q); !st) return Unexpected{st.error()};
  return q;
}

std::vector<NamedPose> demo_poses(const CameraFrame& camera, bool validation) {
  const auto& left = validation ? left_validation_poses() : left_calibration_poses();
  if (camera.optical_link_name.find("right") == std::string::npos) return left;
  std::vector<NamedPose> out;
  for (const auto& p : left) out.push_back(mirrored(p));
  return out;
}

SimFrame render_frame(const robot::RobotModel& model, const SimCamera& camera,
                      const std::vector<double>& q, double noise_sigma_1m, std::uint32_t seed) {
  SimFrame f;
  f.link_poses.resize(model.link_count());
  model.forward_kinematics(q, f.link_poses);
  const auto n = static_cast<std::size_t>(camera.intrinsics.width) *
                 static_cast<std::size_t>(camera.intrinsics.height);
  f.depth_mm.assign(n, 0);
  f.truth.assign(n, depth::TruthLabel::kNoReturn);
  depth::DepthSimOptions options;
  options.noise_sigma_1m = noise_sigma_1m;
  options.seed = seed;
  const Eigen::Isometry3d base_T_camera =
      f.link_poses[camera.frame.mount_link] * camera.mount_T_camera_true;
  depth::render_depth(model, f.link_poses, base_T_camera, camera.intrinsics, {}, options,
                      f.depth_mm, f.truth);
  return f;
}

CalibrationView simulate_view(const robot::RobotModel& model, const SimCamera& camera,
                              const std::vector<double>& q, const SimSessionOptions& options,
                              std::uint32_t pose_index) {
  std::vector<std::vector<std::uint16_t>> frames;
  CalibrationView view;
  for (int i = 0; i < std::max(options.frames_per_pose, 1); ++i) {
    const auto seed = options.seed * 7919U + pose_index * 131U + static_cast<std::uint32_t>(i);
    SimFrame f = render_frame(model, camera, q, options.noise_sigma_1m, seed);
    frames.push_back(std::move(f.depth_mm));
    view.link_poses = std::move(f.link_poses);
  }
  std::vector<std::span<const std::uint16_t>> spans(frames.begin(), frames.end());
  view.depth_mm.assign(frames.front().size(), 0);
  temporal_median(spans, view.depth_mm);
  return view;
}

Expected<std::vector<CalibrationView>, std::string> simulate_views(
    const robot::RobotModel& model, const SimCamera& camera, const std::vector<NamedPose>& poses,
    const SimSessionOptions& options, const ProgressSink& progress) {
  std::vector<CalibrationView> views;
  for (std::size_t k = 0; k < poses.size(); ++k) {
    auto q = joint_positions(model, poses[k]);
    if (!q) return Unexpected{"arm pose " + std::to_string(k + 1) + ": " + q.error()};
    if (progress) {
      progress("pose " + std::to_string(k + 1) + " of " + std::to_string(poses.size()) + ": " +
               std::to_string(options.frames_per_pose) + " frames, temporal median");
    }
    views.push_back(simulate_view(model, camera, *q, options, static_cast<std::uint32_t>(k)));
  }
  return views;
}

Expected<std::vector<std::size_t>, std::string> validation_pixels_left(
    const robot::RobotModel& model, const SimCamera& camera, const std::vector<NamedPose>& poses,
    const std::vector<Eigen::Isometry3d>& mounts, const depth::SelfFilterParams& filter,
    const SimSessionOptions& options) {
  std::vector<std::size_t> left(mounts.size(), 0);
  for (std::size_t k = 0; k < poses.size(); ++k) {
    auto q = joint_positions(model, poses[k]);
    if (!q) return Unexpected{"validation pose " + std::to_string(k + 1) + ": " + q.error()};
    const SimFrame frame = render_frame(model, camera, *q, options.noise_sigma_1m,
                                        options.seed * 104729U + static_cast<std::uint32_t>(k));
    for (std::size_t m = 0; m < mounts.size(); ++m) {
      left[m] += robot_pixels_left(model, camera, frame, mounts[m], filter);
    }
  }
  return left;
}

std::size_t robot_pixels_left(const robot::RobotModel& model, const SimCamera& camera,
                              const SimFrame& frame, const Eigen::Isometry3d& mount_T_camera_used,
                              const depth::SelfFilterParams& filter) {
  depth::SelfFilter self_filter(model, camera.intrinsics, filter, /*keep_points=*/false);
  std::vector<depth::PixelClass> classes(frame.depth_mm.size());
  self_filter.process(frame.depth_mm, camera.intrinsics.width, camera.intrinsics.height,
                      frame.link_poses[camera.frame.mount_link] * mount_T_camera_used,
                      frame.link_poses, classes);
  return depth::score_filter(frame.truth, classes).robot_left;
}

}  // namespace safetrack::calibration
