// Extrinsic calibration with the arm as target (drivers/calibration), on the simulated demo
// robot (config/robot/demo_manipulator.urdf): its rear-left camera on the pan/tilt chain, at the
// mount config/sim-depth.yaml gives it, the arm at the five demo poses, Kinect-like noise.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "safetrack/calibration/calibration.hpp"
#include "safetrack/calibration/camera_frame.hpp"
#include "safetrack/calibration/sim_session.hpp"
#include "safetrack/calibration/temporal_median.hpp"
#include "safetrack/depth/depth_sim.hpp"
#include "safetrack/robot_model/urdf_loader.hpp"

namespace {
using namespace safetrack;
using namespace safetrack::calibration;

constexpr double kDeg = M_PI / 180.0;

const robot::RobotModel& demo_model() {
  static const robot::RobotModel model = [] {
    auto m = robot::load_urdf_file(SAFETRACK_DEMO_URDF);
    if (!m) throw std::runtime_error(m.error());
    return std::move(*m);
  }();
  return model;
}

/// config/sim-depth.yaml's rear_left_cam.
const MountPose kRearLeft{-0.389, 0.2425, 0.59, 150.0, 0.0, 0.0};

SimCamera rear_left_camera() {
  return make_sim_camera(demo_model(), kRearLeft, {});
}

/// The five demo poses, simulated once for every test.
const std::vector<CalibrationView>& demo_views() {
  static const std::vector<CalibrationView> views = [] {
    std::vector<CalibrationView> out;
    const SimCamera cam = rear_left_camera();
    std::uint32_t k = 0;
    for (const auto& pose : demo_poses(cam.frame, /*validation=*/false)) {
      auto q = joint_positions(demo_model(), pose);
      if (!q) throw std::runtime_error(q.error());
      out.push_back(simulate_view(demo_model(), cam, *q, SimSessionOptions{}, k++));
    }
    return out;
  }();
  return views;
}

Eigen::Isometry3d perturbed(const Eigen::Isometry3d& truth, std::uint32_t seed,
                            double translation_m, double rotation_deg) {
  return perturbed_mount(truth, seed, translation_m, rotation_deg, /*up_to=*/false);
}

CalibrationProblem demo_problem(const Eigen::Isometry3d& initial) {
  const SimCamera cam = rear_left_camera();
  CalibrationProblem p;
  p.model = &demo_model();
  p.intrinsics = cam.intrinsics;
  p.mount_link = cam.frame.mount_link;
  p.mount_T_camera_initial = initial;
  return p;
}

// ---------------------------------------------------------------------------------------------

TEST(TemporalMedian, MedianOfValidReadingsPerPixel) {
  const std::vector<std::uint16_t> a{1000, 0, 500, 7, 0};
  const std::vector<std::uint16_t> b{1010, 0, 0, 9, 0};
  const std::vector<std::uint16_t> c{1300, 800, 520, 8, 0};
  const std::vector<std::uint16_t> d{990, 0, 510, 6, 40};
  const std::vector<std::uint16_t> e{1005, 0, 530, 2000, 0};
  std::vector<std::span<const std::uint16_t>> frames{a, b, c, d, e};
  std::vector<std::uint16_t> out(5, 1);
  ASSERT_TRUE(temporal_median(frames, out));
  EXPECT_EQ(out[0], 1005);  // the 1300 outlier does not move it
  EXPECT_EQ(out[1], 0);     // one reading in five: flicker, not a surface
  EXPECT_EQ(out[2], 510);   // four readings: the lower middle one
  EXPECT_EQ(out[3], 8);     // the 2000 outlier does not move it
  EXPECT_EQ(out[4], 0);
}

TEST(TemporalMedian, RefusesMismatchedOrEmptySeries) {
  const std::vector<std::uint16_t> a{1, 2, 3};
  const std::vector<std::uint16_t> shorter{1, 2};
  std::vector<std::uint16_t> out(3, 9);
  std::vector<std::span<const std::uint16_t>> mismatched{a, shorter};
  EXPECT_FALSE(temporal_median(mismatched, out));
  EXPECT_FALSE(temporal_median({}, out));
  EXPECT_EQ(out, (std::vector<std::uint16_t>{9, 9, 9}));
}

TEST(TemporalMedian, RemovesMostOfTheDepthNoise) {
  const SimCamera cam = rear_left_camera();
  auto q = joint_positions(demo_model(), demo_poses(cam.frame, false).front());
  ASSERT_TRUE(q);
  const SimFrame exact = render_frame(demo_model(), cam, *q, 0.0, 1);
  const SimFrame one = render_frame(demo_model(), cam, *q, 0.0015, 11);
  const CalibrationView median = simulate_view(demo_model(), cam, *q, SimSessionOptions{}, 0);
  double single2 = 0.0, median2 = 0.0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < exact.depth_mm.size(); ++i) {
    if (exact.truth[i] != depth::TruthLabel::kRobot || one.depth_mm[i] == 0 ||
        median.depth_mm[i] == 0) {
      continue;
    }
    single2 += std::pow(one.depth_mm[i] - exact.depth_mm[i], 2);
    median2 += std::pow(median.depth_mm[i] - exact.depth_mm[i], 2);
    ++n;
  }
  ASSERT_GT(n, 10000U);
  // Five frames: the median's variance is about 0.29 of one frame's (plus millimetre rounding).
  EXPECT_LT(median2, 0.6 * single2);
}

TEST(CameraFrame, MountFormRoundTripsAndFindsThePanTiltLink) {
  const MountPose m{-0.4, 0.25, 0.6, 150.0, 12.0, -3.0};
  const MountPose back = mount_from_optical(optical_from_mount(m));
  EXPECT_NEAR(back.x_m, m.x_m, 1e-12);
  EXPECT_NEAR(back.yaw_deg, m.yaw_deg, 1e-9);
  EXPECT_NEAR(back.pitch_deg, m.pitch_deg, 1e-9);
  EXPECT_NEAR(back.roll_deg, m.roll_deg, 1e-9);
  // Optical z looks along the body's x: heading 150 deg, 12 deg down.
  const Eigen::Vector3d z = optical_from_mount(m).linear().col(2);
  EXPECT_NEAR(std::atan2(z.y(), z.x()), 150.0 * kDeg, 1e-9);
  EXPECT_NEAR(std::asin(-z.z()), 12.0 * kDeg, 1e-9);

  const CameraFrame f = find_camera_frame(demo_model(), optical_from_mount(kRearLeft));
  // The camera's true pose relative to its tilt link reproduces the config's mount at home.
  const SimCamera cam = rear_left_camera();
  auto home = demo_model().forward_kinematics(std::span<const robot::NamedJointPosition>{});
  const MountPose at_home =
      mount_from_optical((*home)[cam.frame.mount_link] * cam.mount_T_camera_true);
  EXPECT_NEAR(at_home.x_m, kRearLeft.x_m, 1e-9);
  EXPECT_NEAR(at_home.yaw_deg, kRearLeft.yaw_deg, 1e-9);
  EXPECT_EQ(f.optical_link_name, "camera_rear_left_optical_frame");
  EXPECT_EQ(f.mount_link_name, "camera_rear_left_link");  // the tilt joint's child
  // A camera nowhere near a URDF frame is fixed to the base.
  const CameraFrame none = find_camera_frame(demo_model(), optical_from_mount({2, 2, 1, 0, 0, 0}));
  EXPECT_EQ(none.optical_link, -1);
  EXPECT_EQ(none.mount_link, demo_model().root_link());
}

TEST(VisibleReference, OnlySurfacesTheCameraSees) {
  const SimCamera cam = rear_left_camera();
  auto q = joint_positions(demo_model(), demo_poses(cam.frame, false).front());
  ASSERT_TRUE(q);
  const SimFrame exact = render_frame(demo_model(), cam, *q, 0.0, 1);
  const Eigen::Isometry3d base_T_camera =
      exact.link_poses[cam.frame.mount_link] * cam.mount_T_camera_true;
  const auto targets = target_links_for(demo_model(), cam.frame.mount_link);
  const auto ref = visible_reference_cloud(demo_model(), exact.link_poses, targets, base_T_camera,
                                           cam.intrinsics, 1, 4.0);
  ASSERT_GT(ref.size(), 10000U);
  // Every reference point is the first surface along its pixel's ray: the exact rendering of the
  // scene has the same depth there (the hidden back sides of the links are not in it).
  std::size_t front = 0;
  for (const auto& p : ref) {
    const auto u =
        static_cast<int>(std::lround(cam.intrinsics.fx * p.x() / p.z() + cam.intrinsics.cx));
    const auto v =
        static_cast<int>(std::lround(cam.intrinsics.fy * p.y() / p.z() + cam.intrinsics.cy));
    const auto i = static_cast<std::size_t>(v * cam.intrinsics.width + u);
    if (std::abs(exact.depth_mm[i] * 0.001 - p.z()) < 0.0011) ++front;
  }
  EXPECT_EQ(front, ref.size());
  std::size_t robot_pixels = 0;
  for (auto t : exact.truth) robot_pixels += t == depth::TruthLabel::kRobot ? 1 : 0;
  EXPECT_EQ(ref.size(), robot_pixels);  // and all of what it sees of the robot

  // From a camera looking the other way, nothing of the arm is visible.
  const Eigen::Isometry3d away = base_T_camera * Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitY());
  std::vector<bool> arm(demo_model().link_count(), false);
  for (std::size_t l = 0; l < arm.size(); ++l) {
    arm[l] = demo_model().links()[l].name.rfind("arm_link", 0) == 0;
  }
  EXPECT_TRUE(
      visible_reference_cloud(demo_model(), exact.link_poses, arm, away, cam.intrinsics, 1, 4.0)
          .empty());
  // The camera's own pan/tilt housing is not part of the target.
  const auto own = static_cast<std::size_t>(demo_model().link_index("camera_rear_left_link"));
  EXPECT_FALSE(targets[own]);
  EXPECT_TRUE(targets[static_cast<std::size_t>(demo_model().link_index("arm_link3"))]);
}

class Convergence : public ::testing::TestWithParam<std::uint32_t> {};

TEST_P(Convergence, GicpFromTenCentimetresAndTenDegrees) {
  const SimCamera cam = rear_left_camera();
  const Eigen::Isometry3d initial = perturbed(cam.mount_T_camera_true, GetParam(), 0.10, 10.0);
  const CalibrationResult r = calibrate(demo_problem(initial), demo_views(), CalibrationParams{},
                                        [](const std::string& line) { std::puts(line.c_str()); });
  EXPECT_TRUE(r.accepted) << r.reason;
  const PoseError e = pose_error(cam.mount_T_camera_true, r.mount_T_camera);
  EXPECT_LT(e.translation_m, 0.003);
  EXPECT_LT(e.rotation_rad, 0.2 * kDeg);
  EXPECT_GT(r.fitness, 0.8);
  EXPECT_LT(r.rms_m, 0.01);
  ASSERT_TRUE(r.have_leave_one_out);
  for (std::size_t a = 0; a < 3; ++a) EXPECT_LT(r.loo_spread[a], 0.005);
  EXPECT_GT(r.pose_diversity_m, 0.01);
}

INSTANTIATE_TEST_SUITE_P(Seeds, Convergence, ::testing::Values(1U, 2U, 3U));

TEST(Refusal, TooFewArmPoints) {
  // The arm straight up at its home pose: never in the view of the panned camera.
  const SimCamera cam = rear_left_camera();
  NamedPose pose{{"camera_rear_left_pan_joint", -1.5}, {"camera_rear_left_tilt_joint", 0.1}};
  auto q = joint_positions(demo_model(), pose);
  ASSERT_TRUE(q);
  std::vector<CalibrationView> views{simulate_view(demo_model(), cam, *q, {}, 0)};
  const CalibrationResult r =
      calibrate(demo_problem(cam.mount_T_camera_true), views, CalibrationParams{});
  EXPECT_FALSE(r.accepted);
  EXPECT_NE(r.reason.find("too few arm points"), std::string::npos) << r.reason;
}

TEST(Refusal, IllConditionedGeometry) {
  // A wall seen face-on: a plane fixes only depth and two tilts.
  robot::Link base{"base_link", {}};
  robot::Link wall{"wall",
                   {robot::CollisionShape{Eigen::Isometry3d::Identity(),
                                          robot::BoxShape{Eigen::Vector3d(0.05, 0.6, 0.6)}}}};
  robot::Joint slide;
  slide.name = "wall_joint";
  slide.type = robot::JointType::kPrismatic;
  slide.parent_link = "base_link";
  slide.child_link = "wall";
  slide.origin = Eigen::Isometry3d(Eigen::Translation3d(1.5, 0, 1));
  slide.axis = Eigen::Vector3d::UnitX();
  slide.limits.lower = -1;
  slide.limits.upper = 1;
  auto model = robot::RobotModel::create("wall", {base, wall}, {slide});
  ASSERT_TRUE(model) << model.error();
  SimCamera cam;
  cam.frame.mount_link = 0;
  cam.mount_T_camera_true = optical_from_mount({0, 0, 1, 0, 0, 0});
  std::vector<CalibrationView> views;
  for (std::uint32_t k = 0; k < 3; ++k) {
    std::vector<double> q{0.1 * k};
    views.push_back(simulate_view(*model, cam, q, {}, k));
  }
  CalibrationProblem p;
  p.model = &*model;
  p.mount_link = 0;
  p.mount_T_camera_initial = perturbed(cam.mount_T_camera_true, 5, 0.02, 1.0);
  const CalibrationResult r = calibrate(p, views, CalibrationParams{});
  EXPECT_FALSE(r.accepted);
  EXPECT_NE(r.reason.find("ill-conditioned geometry"), std::string::npos) << r.reason;
  EXPECT_LT(r.conditioning, CalibrationParams{}.min_conditioning);
}

TEST(Refusal, LeaveOnePoseOutSpreadAboveTheBound) {
  const SimCamera cam = rear_left_camera();
  CalibrationParams params;
  params.max_loo_translation_m = 1e-6;  // no real calibration is this stable
  const CalibrationResult r = calibrate(
      demo_problem(perturbed(cam.mount_T_camera_true, 4, 0.05, 5.0)), demo_views(), params);
  EXPECT_FALSE(r.accepted);
  EXPECT_NE(r.reason.find("leave-one-pose-out spread"), std::string::npos) << r.reason;
}

TEST(Refusal, ResultFarFromTheInitialGuess) {
  const SimCamera cam = rear_left_camera();
  CalibrationParams params;
  params.max_correction_m = 0.05;
  const CalibrationResult r = calibrate(
      demo_problem(perturbed(cam.mount_T_camera_true, 6, 0.10, 3.0)), demo_views(), params);
  EXPECT_FALSE(r.accepted);
  EXPECT_NE(r.reason.find("far from the initial guess"), std::string::npos) << r.reason;
  // The estimate itself is still reported (for the message), just not accepted.
  EXPECT_LT(pose_error(cam.mount_T_camera_true, r.mount_T_camera).translation_m, 0.01);
}

TEST(Refusal, TooFewPosesToJudge) {
  const SimCamera cam = rear_left_camera();
  const std::span<const CalibrationView> two(demo_views().data(), 2);
  const CalibrationResult r =
      calibrate(demo_problem(perturbed(cam.mount_T_camera_true, 7, 0.02, 2.0)), two, {});
  EXPECT_FALSE(r.accepted);
  EXPECT_NE(r.reason.find("needs at least 3"), std::string::npos) << r.reason;
}

TEST(Refusal, MismatchedInput) {
  const SimCamera cam = rear_left_camera();
  std::vector<CalibrationView> views{demo_views().front()};
  views.front().depth_mm.resize(100);
  const CalibrationResult r =
      calibrate(demo_problem(cam.mount_T_camera_true), views, CalibrationParams{});
  EXPECT_FALSE(r.accepted);
  EXPECT_NE(r.reason.find("arm pose 1"), std::string::npos) << r.reason;
}

}  // namespace
