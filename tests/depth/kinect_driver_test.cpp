// KinectDriver without a camera (process_frame(), the path acquire() runs on each frame it
// takes): the self-filter follows the joint-position input, and the close-range distance equals a
// brute-force minimum over the self-filtered points. Frames are simulated
// (kinect_driver_scene.hpp). Label core. The same path through a fakenect replay:
// kinect_fakenect_test.cpp.
#include "safetrack/drivers/kinect/kinect_driver.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "kinect_driver_scene.hpp"
#include "safetrack/depth/primitives.hpp"

namespace safetrack::drivers::kinect {
namespace {

using scene::front_mount;
using scene::leaning_arm;
using scene::scene_params;

std::unique_ptr<KinectDriver> make_driver(const KinectParams& params = scene_params()) {
  auto driver =
      KinectDriver::create(params, front_mount(), depth::demo::load_demo_model(), /*rate_hz=*/15);
  if (!driver) throw std::runtime_error(driver.error());
  return std::move(*driver);
}

std::vector<std::size_t> link_indices(const robot::RobotModel& model,
                                      std::span<const std::string> names) {
  std::vector<std::size_t> out;
  for (const auto& name : names) out.push_back(static_cast<std::size_t>(model.link_index(name)));
  return out;
}

std::vector<std::string> arm_link_names() {
  return {"arm_link1", "arm_link2", "arm_link3",          "arm_link4",
          "arm_link5", "arm_link6", "gripper_finger_link"};
}

/// Batch points within `radius` of the arm's collision primitives placed at `poses`.
int points_near_arm(const robot::RobotModel& model, std::span<const Eigen::Isometry3d> poses,
                    std::span<const ObstaclePoint> points, double radius) {
  const auto names = arm_link_names();
  const auto prims = depth::make_primitives(model, link_indices(model, names));
  int near = 0;
  for (const ObstaclePoint& q : points) {
    for (const depth::Primitive& p : prims) {
      const Eigen::Vector3d in_shape =
          (poses[p.link] * p.link_T_shape).inverse() * Eigen::Vector3d(q.x_m, q.y_m, q.z_m);
      if (depth::distance_to_primitive(p, in_shape) <= radius) {
        ++near;
        break;
      }
    }
  }
  return near;
}

struct BruteForce {
  double distance_m{std::numeric_limits<double>::infinity()};
  std::size_t link{0};
};

/// Minimum over every point and every primitive of the monitored links of the distance to the
/// padded primitive; +inf beyond max_distance_m. The points come from a SelfFilter of its own with
/// the driver's settings, on the same frame and link poses (the filter is deterministic).
BruteForce brute_force_close_range(const KinectDriver& driver, const KinectParams& params,
                                   std::span<const std::uint16_t> depth_mm) {
  const robot::RobotModel& model = driver.model();
  depth::SelfFilter filter(model, params.camera_intrinsics(), params.filter, /*keep_points=*/true);
  const auto fr = filter.process(depth_mm, 640, 480, driver.base_T_camera(), driver.link_poses());
  EXPECT_EQ(fr.status, depth::FrameStatus::kOk);
  const auto prims = depth::make_primitives(model, link_indices(model, driver.close_range_links()));
  BruteForce best;
  for (const depth::Primitive& p : prims) {
    const Eigen::Isometry3d shape_T_base = (driver.link_poses()[p.link] * p.link_T_shape).inverse();
    for (const ObstaclePoint& q : fr.points) {
      const double d = std::max(
          depth::distance_to_primitive(p, shape_T_base * Eigen::Vector3d(q.x_m, q.y_m, q.z_m)) -
              params.close_range.padding_m,
          0.0);
      if (d < best.distance_m) best = {d, p.link};
    }
  }
  if (best.distance_m > params.close_range.max_distance_m) {
    best.distance_m = std::numeric_limits<double>::infinity();
  }
  return best;
}

TEST(KinectDriverTest, JointInputFiltersTheMovedArm) {
  auto following = make_driver();
  auto at_home = make_driver();  // no joint input: the home pose forever
  const std::vector<double> q = leaning_arm(following->model());
  JointPositionsInput input;
  scene::publish(input, scene::to_joint_positions(q, 1));
  following->set_joint_input(&input);
  const std::vector<std::uint16_t> frame = scene::render(*following, q, {});

  std::vector<ObstaclePoint> out_following(2000);
  std::vector<ObstaclePoint> out_home(2000);
  const AcquireResult rf = following->process_frame(100, frame, out_following);
  const AcquireResult rh = at_home->process_frame(100, frame, out_home);
  ASSERT_EQ(rf.status, AcquireResult::Status::kBatch);
  ASSERT_EQ(rh.status, AcquireResult::Status::kBatch);
  EXPECT_EQ(following->kinect_counters().joint_updates, 1U);
  EXPECT_EQ(at_home->kinect_counters().joint_updates, 0U);

  // The link poses are the forward kinematics of the input.
  std::vector<Eigen::Isometry3d> expected(following->model().link_count());
  ASSERT_TRUE(following->model().forward_kinematics(q, expected));
  for (std::size_t l = 0; l < expected.size(); ++l) {
    EXPECT_TRUE(following->link_poses()[l].isApprox(expected[l], 1e-12)) << l;
  }

  // Only the robot and the floor are in view: following the joints, (almost) nothing is left;
  // at the home pose, the leaning arm's pixels are obstacles next to the arm.
  const auto& kf = following->kinect_counters();
  const auto& kh = at_home->kinect_counters();
  EXPECT_GT(kf.last_robot_pixels, kh.last_robot_pixels + 3000);
  EXPECT_LT(kf.last_kept_pixels, 50U);
  EXPECT_GT(kh.last_kept_pixels, 3000U);
  const std::span<const ObstaclePoint> pf(out_following.data(), rf.point_count);
  const std::span<const ObstaclePoint> ph(out_home.data(), rh.point_count);
  EXPECT_LE(points_near_arm(following->model(), expected, pf, 0.15), 1);
  EXPECT_GE(points_near_arm(following->model(), expected, ph, 0.15), 10);
}

TEST(KinectDriverTest, KeepsTheLastJointPositionsAndIgnoresMismatches) {
  auto driver = make_driver();
  const robot::RobotModel& model = driver->model();
  const std::vector<double> q = leaning_arm(model);
  JointPositionsInput input;
  driver->set_joint_input(&input);
  std::vector<std::uint16_t> frame = scene::render(*driver, q, {});
  std::vector<ObstaclePoint> out(2000);
  std::vector<Eigen::Isometry3d> home(model.link_count());
  ASSERT_TRUE(model.forward_kinematics(model.zero_positions(), home));
  std::vector<Eigen::Isometry3d> leaning(model.link_count());
  ASSERT_TRUE(model.forward_kinematics(q, leaning));
  const std::size_t arm_link = static_cast<std::size_t>(model.link_index("arm_link3"));

  // Nothing published yet: the home pose.
  driver->process_frame(1, frame, out);
  EXPECT_TRUE(driver->link_poses()[arm_link].isApprox(home[arm_link]));

  // Another model's joint count, then a NaN: both ignored, the pose stays.
  JointPositions wrong = scene::to_joint_positions(q, 2);
  wrong.count = static_cast<std::uint32_t>(model.joint_count() - 1);
  scene::publish(input, wrong);
  frame[0] ^= 1U;  // a new frame (an identical one is rejected as stuck)
  driver->process_frame(2, frame, out);
  JointPositions not_finite = scene::to_joint_positions(q, 3);
  not_finite.by_joint_index[1] = std::numeric_limits<double>::quiet_NaN();
  scene::publish(input, not_finite);
  frame[0] ^= 1U;
  driver->process_frame(3, frame, out);
  EXPECT_EQ(driver->kinect_counters().joint_updates_rejected, 2U);
  EXPECT_EQ(driver->kinect_counters().joint_updates, 0U);
  EXPECT_TRUE(driver->link_poses()[arm_link].isApprox(home[arm_link]));

  // A good value is used, and kept for the following frames while nothing newer arrives.
  scene::publish(input, scene::to_joint_positions(q, 4));
  for (int i = 0; i < 3; ++i) {
    frame[0] ^= 1U;
    const AcquireResult r = driver->process_frame(4 + i, frame, out);
    ASSERT_EQ(r.status, AcquireResult::Status::kBatch);
    EXPECT_TRUE(driver->link_poses()[arm_link].isApprox(leaning[arm_link], 1e-12));
    EXPECT_LT(driver->kinect_counters().last_kept_pixels, 50U);
  }
  EXPECT_EQ(driver->kinect_counters().joint_updates, 1U);
  EXPECT_EQ(driver->kinect_counters().frames, 6U);
}

// A bad frame names its cause with the result (issue 11, item 12), held until a good frame: a
// covered camera (no valid pixel) is blind. (A hung one, the same frame again, makes no batch
// and goes stale, named by its stuck-frame count.)
TEST(KinectDriverTest, BadFramesNameTheirCause) {
  auto driver = make_driver();
  std::vector<ObstaclePoint> out(2000);
  std::vector<std::uint16_t> frame = scene::render(*driver, leaning_arm(driver->model()), {});
  const std::vector<std::uint16_t> covered(frame.size(), 0);
  AcquireResult r = driver->process_frame(1, covered, out);
  EXPECT_NE(r.status, AcquireResult::Status::kBatch);
  EXPECT_EQ(r.condition, SensorCondition::kBlind);
  EXPECT_EQ(r.fault, SensorFault::kTooFewReturns);
  r = driver->process_frame(2, frame, out);
  ASSERT_EQ(r.status, AcquireResult::Status::kBatch);
  EXPECT_EQ(r.condition, SensorCondition::kOk);
  EXPECT_EQ(r.fault, SensorFault::kNone);
}

TEST(KinectDriverTest, CloseRangeEqualsBruteForce) {
  const KinectParams params = scene_params();
  auto driver = make_driver(params);
  const std::vector<double> q = leaning_arm(driver->model());
  JointPositionsInput input;
  scene::publish(input, scene::to_joint_positions(q, 1));
  driver->set_joint_input(&input);
  // A person half a metre beside the arm's end, between it and the camera.
  const std::vector<depth::SimObstacle> person{scene::standing_cylinder(1.2, 0.5)};
  const std::vector<std::uint16_t> frame = scene::render(*driver, q, person, 0.0015, 3);
  std::vector<ObstaclePoint> out(2000);
  const AcquireResult r = driver->process_frame(42, frame, out);
  ASSERT_EQ(r.status, AcquireResult::Status::kBatch);
  EXPECT_EQ(driver->kinect_counters().joint_updates, 1U);

  const BruteForce ref = brute_force_close_range(*driver, params, frame);
  ASSERT_TRUE(std::isfinite(ref.distance_m));
  EXPECT_GT(ref.distance_m, 0.2);  // the person, not arm leftovers
  EXPECT_LT(ref.distance_m, 0.6);
  EXPECT_NEAR(r.close_range_min_distance_m, ref.distance_m, 1e-5);
  const KinectCloseRange& cr = driver->last_close_range();
  EXPECT_EQ(cr.stamp_ns, 42);
  EXPECT_EQ(cr.min_distance_m, r.close_range_min_distance_m);
  EXPECT_EQ(cr.link, driver->model().links()[ref.link].name);
  // The reported closest point is on the person (within the noise).
  const Eigen::Vector2d closest_xy(cr.closest.x_m, cr.closest.y_m);
  EXPECT_NEAR((closest_xy - Eigen::Vector2d(1.2, 0.5)).norm(), 0.15, 0.03);
}

TEST(KinectDriverTest, CloseRangeIsInfiniteWithNothingNear) {
  const KinectParams params = scene_params();
  auto driver = make_driver(params);
  const std::vector<double> q = leaning_arm(driver->model());
  JointPositionsInput input;
  scene::publish(input, scene::to_joint_positions(q, 1));
  driver->set_joint_input(&input);
  // A person behind the robot, more than max_distance_m (1.5 m) from every monitored link.
  const std::vector<depth::SimObstacle> far_person{scene::standing_cylinder(-2.5, 1.5, 0.2)};
  const std::vector<std::uint16_t> frame = scene::render(*driver, q, far_person, 0.0015, 4);
  std::vector<ObstaclePoint> out(2000);
  const AcquireResult r = driver->process_frame(7, frame, out);
  ASSERT_EQ(r.status, AcquireResult::Status::kBatch);
  EXPECT_GT(r.point_count, 5U);                           // the person is seen ...
  EXPECT_TRUE(std::isinf(r.close_range_min_distance_m));  // ... but is not near
  EXPECT_GT(r.close_range_min_distance_m, 0.0F);
  EXPECT_TRUE(std::isinf(brute_force_close_range(*driver, params, frame).distance_m));
  EXPECT_TRUE(driver->last_close_range().link.empty());
}

TEST(KinectDriverTest, DefaultMonitoredLinksAreTheMovedOnes) {
  auto driver = make_driver();
  std::vector<std::string> links(driver->close_range_links().begin(),
                                 driver->close_range_links().end());
  std::sort(links.begin(), links.end());
  // The arm and the two pan/tilt camera mounts; not the base, lidars or arm base (fixed joints).
  std::vector<std::string> expected = arm_link_names();
  for (const char* c : {"camera_rear_left_pan_link", "camera_rear_left_link",
                        "camera_rear_right_pan_link", "camera_rear_right_link"}) {
    expected.emplace_back(c);
  }
  std::sort(expected.begin(), expected.end());
  EXPECT_EQ(links, expected);
}

TEST(KinectDriverTest, CloseRangeKeys) {
  KinectParams params = scene_params();
  params.close_range.links = " arm_link2,arm_link3 ,, ";
  auto listed = make_driver(params);
  EXPECT_EQ(std::vector<std::string>(listed->close_range_links().begin(),
                                     listed->close_range_links().end()),
            (std::vector<std::string>{"arm_link2", "arm_link3"}));

  params.close_range.links = "arm_link2, arm_link9";
  auto unknown = KinectDriver::create(params, front_mount(), depth::demo::load_demo_model(), 15);
  ASSERT_FALSE(unknown.has_value());
  EXPECT_NE(unknown.error().find("close_range.links"), std::string::npos) << unknown.error();
  EXPECT_NE(unknown.error().find("arm_link9"), std::string::npos) << unknown.error();

  // Disabled, or without a robot model: not computed (NaN).
  params.close_range.links.clear();
  params.close_range.enabled = false;
  auto disabled = make_driver(params);
  EXPECT_TRUE(disabled->close_range_links().empty());
  const std::vector<double> home = disabled->model().zero_positions();
  const std::vector<std::uint16_t> frame = scene::render(*disabled, home, {});
  std::vector<ObstaclePoint> out(2000);
  const AcquireResult rd = disabled->process_frame(1, frame, out);
  ASSERT_EQ(rd.status, AcquireResult::Status::kBatch);
  EXPECT_TRUE(std::isnan(rd.close_range_min_distance_m));
  EXPECT_TRUE(std::isnan(disabled->last_close_range().min_distance_m));

  auto no_model = KinectDriver::create(scene_params(), front_mount(), std::filesystem::path{}, 15);
  ASSERT_TRUE(no_model.has_value()) << no_model.error();
  EXPECT_TRUE((*no_model)->close_range_links().empty());
  const AcquireResult rn = (*no_model)->process_frame(1, frame, out);
  ASSERT_EQ(rn.status, AcquireResult::Status::kBatch);
  EXPECT_TRUE(std::isnan(rn.close_range_min_distance_m));
}

}  // namespace
}  // namespace safetrack::drivers::kinect
