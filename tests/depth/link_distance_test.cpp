// Close-range link distance on the PCL octree (drivers/depth/link_distance) against a brute-force
// reference written independently here (closest point by clamping).
#include "safetrack/depth/link_distance.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "demo_scene.hpp"
#include "safetrack/depth/self_filter.hpp"

namespace safetrack::depth {
namespace {

/// Distance from p (shape frame) to the primitive, through its closest point.
double reference_distance(const Primitive& s, const Eigen::Vector3d& p) {
  Eigen::Vector3d closest = p;
  switch (s.kind) {
    case Primitive::Kind::kBox:
      closest = p.cwiseMax(-s.half).cwiseMin(s.half);
      break;
    case Primitive::Kind::kCylinder: {
      const Eigen::Vector2d xy(p.x(), p.y());
      const double r = xy.norm();
      const Eigen::Vector2d cxy = r > s.half.x() ? Eigen::Vector2d(xy * (s.half.x() / r)) : xy;
      closest = Eigen::Vector3d(cxy.x(), cxy.y(), std::clamp(p.z(), -s.half.z(), s.half.z()));
      break;
    }
    case Primitive::Kind::kSphere: {
      const double r = p.norm();
      closest = r > s.half.x() ? Eigen::Vector3d(p * (s.half.x() / r)) : p;
      break;
    }
  }
  return (p - closest).norm();
}

std::vector<double> brute_force(const LinkDistanceMonitor& mon, std::span<const std::size_t> links,
                                std::span<const Eigen::Isometry3d> poses,
                                std::span<const ObstaclePoint> points,
                                const LinkDistanceParams& params) {
  std::vector<double> best(links.size(), std::numeric_limits<double>::infinity());
  for (std::size_t k = 0; k < links.size(); ++k) {
    for (const Primitive& p : mon.primitives()) {
      if (p.link != links[k]) continue;
      const Eigen::Isometry3d inv = (poses[p.link] * p.link_T_shape).inverse();
      for (const ObstaclePoint& q : points) {
        const double d = std::max(
            reference_distance(p, inv * Eigen::Vector3d(q.x_m, q.y_m, q.z_m)) - params.padding_m,
            0.0);
        best[k] = std::min(best[k], d);
      }
    }
    if (best[k] > params.max_distance_m) best[k] = std::numeric_limits<double>::infinity();
  }
  return best;
}

std::vector<std::string> arm_links() {
  return {"arm_link1", "arm_link2", "arm_link3",          "arm_link4",
          "arm_link5", "arm_link6", "gripper_finger_link"};
}

TEST(LinkDistanceTest, PrimitiveDistancesByHand) {
  Primitive box{0, Eigen::Isometry3d::Identity(), Primitive::Kind::kBox, {0.5, 0.2, 0.1}};
  EXPECT_DOUBLE_EQ(distance_to_primitive(box, {1.5, 0, 0}), 1.0);
  EXPECT_DOUBLE_EQ(distance_to_primitive(box, {0.8, 0.6, 0}), 0.5);  // (0.3, 0.4) -> 0.5
  EXPECT_DOUBLE_EQ(distance_to_primitive(box, {0.1, 0.1, 0}), 0.0);
  Primitive cyl{0, Eigen::Isometry3d::Identity(), Primitive::Kind::kCylinder, {0.1, 0.1, 0.5}};
  EXPECT_NEAR(distance_to_primitive(cyl, {0.4, 0, 0}), 0.3, 1e-12);
  EXPECT_NEAR(distance_to_primitive(cyl, {0, 0, 0.9}), 0.4, 1e-12);
  EXPECT_NEAR(distance_to_primitive(cyl, {0.4, 0, 0.9}), 0.5, 1e-12);  // (0.3, 0.4)
  Primitive sph{0, Eigen::Isometry3d::Identity(), Primitive::Kind::kSphere, {0.2, 0.2, 0.2}};
  EXPECT_NEAR(distance_to_primitive(sph, {0, 0.5, 0}), 0.3, 1e-12);
}

TEST(LinkDistanceTest, MatchesBruteForceOnRandomClouds) {
  const robot::RobotModel model = demo::load_demo_model();
  const auto names = arm_links();
  LinkDistanceParams params;
  auto mon = LinkDistanceMonitor::create(model, names, params);
  ASSERT_TRUE(mon.has_value()) << mon.error();
  std::vector<std::size_t> links;
  for (const auto& n : names) links.push_back(static_cast<std::size_t>(model.link_index(n)));
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> ux(-1.5, 1.5);
  std::uniform_real_distribution<double> uz(0.0, 2.0);
  std::vector<LinkDistance> out(mon->link_count());
  int finite = 0;
  int zero = 0;
  for (int trial = 0; trial < 12; ++trial) {
    // Random arm configuration within the limits.
    std::vector<double> q = model.zero_positions();
    for (std::size_t j = 0; j < model.joint_count(); ++j) {
      const auto& joint = model.joints()[j];
      if (joint.type == robot::JointType::kRevolute || joint.type == robot::JointType::kPrismatic) {
        q[j] = std::uniform_real_distribution<double>(joint.limits.lower, joint.limits.upper)(rng);
      } else if (joint.type == robot::JointType::kContinuous) {
        q[j] = std::uniform_real_distribution<double>(-4.0, 4.0)(rng);
      }
    }
    std::vector<Eigen::Isometry3d> poses(model.link_count());
    ASSERT_TRUE(model.forward_kinematics(q, poses));
    // Sparse clouds test the growing search and the max-distance cut, dense ones the rest.
    const int n = trial % 3 == 0 ? 30 : (trial % 3 == 1 ? 2000 : 40000);
    std::vector<ObstaclePoint> points;
    for (int i = 0; i < n; ++i) {
      points.push_back(
          {static_cast<float>(ux(rng)), static_cast<float>(ux(rng)), static_cast<float>(uz(rng))});
    }
    mon->set_points(points, poses);
    ASSERT_TRUE(mon->compute(poses, out));
    const auto ref = brute_force(*mon, links, poses, points, params);
    for (std::size_t k = 0; k < links.size(); ++k) {
      ASSERT_EQ(out[k].link, links[k]);
      if (std::isinf(ref[k])) {
        EXPECT_TRUE(std::isinf(out[k].distance_m)) << "trial " << trial << " " << names[k];
        continue;
      }
      ++finite;
      zero += ref[k] == 0.0 ? 1 : 0;
      EXPECT_NEAR(out[k].distance_m, ref[k], 1e-9) << "trial " << trial << " " << names[k];
    }
  }
  // The random clouds exercised both far and touching points.
  EXPECT_GT(finite, 40);
  EXPECT_GT(zero, 3);
}

TEST(LinkDistanceTest, NoPointsMeansInfinity) {
  const robot::RobotModel model = demo::load_demo_model();
  const auto names = arm_links();
  auto mon = LinkDistanceMonitor::create(model, names);
  ASSERT_TRUE(mon.has_value()) << mon.error();
  std::vector<Eigen::Isometry3d> poses(model.link_count());
  ASSERT_TRUE(model.forward_kinematics(model.zero_positions(), poses));
  mon->set_points({}, poses);
  std::vector<LinkDistance> out(mon->link_count());
  ASSERT_TRUE(mon->compute(poses, out));
  for (const auto& d : out) EXPECT_TRUE(std::isinf(d.distance_m));
  // Wrong output size.
  std::vector<LinkDistance> short_out(1);
  EXPECT_FALSE(mon->compute(poses, short_out));
}

TEST(LinkDistanceTest, BadLinkNamesAreErrors) {
  const robot::RobotModel model = demo::load_demo_model();
  const std::vector<std::string> unknown{"arm_link1", "arm_link9"};
  auto a = LinkDistanceMonitor::create(model, unknown);
  ASSERT_FALSE(a.has_value());
  EXPECT_NE(a.error().find("unknown link 'arm_link9'"), std::string::npos) << a.error();
  const std::vector<std::string> empty_link{"camera_rear_left_optical_frame"};
  auto b = LinkDistanceMonitor::create(model, empty_link);
  ASSERT_FALSE(b.has_value());
  EXPECT_NE(b.error().find("no collision geometry"), std::string::npos) << b.error();
}

TEST(LinkDistanceTest, SelfFilteredFrameKeepsTheArmClear) {
  // Unfiltered, the depth points on the arm's own surface are at distance 0 from it; after the
  // self-filter (padding 0.04 m) no point is within 0.04 - 0.02 of a padded link.
  const demo::DemoScene s = demo::make_demo_scene(0.0015);
  const auto names = arm_links();
  LinkDistanceParams params;  // padding 0.02
  auto mon = LinkDistanceMonitor::create(s.model, names, params);
  ASSERT_TRUE(mon.has_value()) << mon.error();
  std::vector<LinkDistance> out(mon->link_count());

  SelfFilterParams no_filter;
  no_filter.padding_m = 0.0;
  no_filter.floor_height_m = -1.0;
  SelfFilter raw(s.model, s.intrinsics, no_filter);
  // Zero padding still removes most robot points; use an empty robot mask instead by giving the
  // raw points straight from a filter that sees no robot: link poses far away.
  std::vector<Eigen::Isometry3d> far(s.link_poses.size(),
                                     Eigen::Isometry3d(Eigen::Translation3d(0, 0, -100)));
  const auto unfiltered = raw.process(s.depth, 640, 480, s.base_T_camera, far);
  mon->set_points(unfiltered.points, s.link_poses);
  ASSERT_TRUE(mon->compute(s.link_poses, out));
  double min_raw = std::numeric_limits<double>::infinity();
  for (const auto& d : out) min_raw = std::min(min_raw, d.distance_m);
  EXPECT_EQ(min_raw, 0.0);

  SelfFilter filt(s.model, s.intrinsics, SelfFilterParams{});
  const auto filtered = filt.process(s.depth, 640, 480, s.base_T_camera, s.link_poses);
  ASSERT_EQ(filtered.status, FrameStatus::kOk);
  mon->set_points(filtered.points, s.link_poses);
  EXPECT_GT(mon->points_in_octree(), 1000U);
  ASSERT_TRUE(mon->compute(s.link_poses, out));
  for (std::size_t k = 0; k < out.size(); ++k) {
    EXPECT_GT(out[k].distance_m, SelfFilterParams{}.padding_m - params.padding_m - 1e-6)
        << names[k];
  }
}

}  // namespace
}  // namespace safetrack::depth
