// Self-filter, height band, grid reduction and bad-frame checks (drivers/depth/self_filter), on
// analytic frames and on the simulated demo scene with ground truth.
#include "safetrack/depth/self_filter.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>

#include "alloc_counter.hpp"
#include "demo_scene.hpp"
#include "safetrack/core/safety_policy.hpp"
#include "safetrack/depth/depth_sim.hpp"

namespace safetrack::depth {
namespace {

constexpr int kW = 640;
constexpr int kH = 480;

/// Optical frame (z forward, x right, y down) looking along base +x from (0, 0, height).
Eigen::Isometry3d camera_looking_forward(double height) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.translation() = Eigen::Vector3d(0, 0, height);
  t.linear() = robot::rotation_from_rpy(-std::numbers::pi / 2, 0, -std::numbers::pi / 2);
  return t;
}

/// A sphere on a prismatic joint: centre at (q, 0, 1) in the base frame.
robot::RobotModel sphere_robot(double radius) {
  robot::Link base{"base", {}};
  robot::Link ball{"ball", {}};
  ball.collisions.resize(1);
  ball.collisions[0].geometry.emplace<robot::SphereShape>(robot::SphereShape{radius});
  robot::Joint j;
  j.name = "slide";
  j.type = robot::JointType::kPrismatic;
  j.parent_link = "base";
  j.child_link = "ball";
  j.origin = Eigen::Translation3d(0, 0, 1.0) * Eigen::Isometry3d::Identity();  // ball at z = 1
  j.axis = Eigen::Vector3d::UnitX();
  j.limits = {0.0, 10.0};
  std::vector<robot::Link> links;
  links.push_back(std::move(base));
  links.push_back(std::move(ball));
  std::vector<robot::Joint> joints{j};
  auto m = robot::RobotModel::create(std::string("ball"), std::move(links), std::move(joints));
  EXPECT_TRUE(m.has_value());
  return std::move(*m);
}

/// A wall at depth 2.0 m, a sphere of radius 0.2 m centred at (2.1, 0, 1.0) (0.1 m behind the
/// wall plane, so the wall crosses it), camera at height 1 m looking along +x.
struct SphereInWall {
  SphereInWall() : poses(m.link_count()) {
    const std::vector<double> q{2.1};
    EXPECT_TRUE(m.forward_kinematics(q, poses));
  }
  robot::RobotModel m{sphere_robot(0.2)};
  std::vector<Eigen::Isometry3d> poses;
  Eigen::Isometry3d cam{camera_looking_forward(1.0)};
};

TEST(SelfFilterTest, RemovesExactlyThePointsWithinPaddingOfASphere) {
  const SphereInWall scene;
  const robot::RobotModel& m = scene.m;
  const auto& poses = scene.poses;
  const Eigen::Isometry3d& cam = scene.cam;
  const CameraIntrinsics in{};
  SelfFilterParams p;
  p.padding_m = 0.05;
  p.floor_height_m = -10;
  p.ceiling_height_m = 10;
  SelfFilter f(m, in, p);
  std::vector<std::uint16_t> depth(kW * kH, 2000);
  std::vector<PixelClass> cls(depth.size());
  const auto r = f.process(depth, kW, kH, cam, poses, cls);
  ASSERT_EQ(r.status, FrameStatus::kOk);
  // Expected per pixel: back-project, distance to the sphere centre <= 0.25 m. Pixels within
  // 1 mm of that boundary are skipped (float rounding).
  std::size_t robot = 0;
  std::size_t checked = 0;
  for (int v = 0; v < kH; ++v) {
    for (int u = 0; u < kW; ++u) {
      const double z = 2.0;
      const Eigen::Vector3d pc((u - in.cx) / in.fx * z, (v - in.cy) / in.fy * z, z);
      const double dist = (cam * pc - Eigen::Vector3d(2.1, 0, 1.0)).norm();
      if (std::abs(dist - 0.25) < 1e-3) continue;
      ++checked;
      const bool inside = dist < 0.25;
      robot += inside ? 1U : 0U;
      ASSERT_EQ(cls[static_cast<std::size_t>(v * kW + u)] == PixelClass::kRobot, inside)
          << "pixel " << u << "," << v << " dist " << dist;
    }
  }
  EXPECT_GT(robot, 10000U);  // the disc of radius sqrt(0.25^2 - 0.1^2) = 0.229 m at 2 m
  EXPECT_GT(checked, 300000U);
  EXPECT_EQ(r.count(PixelClass::kRobot) + r.count(PixelClass::kKept), depth.size());
  // The test touches only the sphere's projected rectangle, not the whole frame.
  EXPECT_LT(f.pixels_tested(), depth.size() / 4);
}

// Robot pixels left: exactly the pixels in the band just outside the padding (distance to the
// sphere's centre in (r + pad, r + pad + band]) that are not floor, none without a band.
TEST(SelfFilterTest, CountsRobotPixelsLeftInTheBandOutsideThePadding) {
  const SphereInWall scene;
  const robot::RobotModel& m = scene.m;
  const auto& poses = scene.poses;
  const Eigen::Isometry3d& cam = scene.cam;
  const CameraIntrinsics in{};
  const std::vector<std::uint16_t> depth(kW * kH, 2000);
  for (const double floor_m : {-10.0, 1.0}) {
    SelfFilterParams p;
    p.padding_m = 0.05;
    p.residual_band_m = 0.03;
    p.floor_height_m = floor_m;  // 1.0: the lower half of the wall is floor, not counted
    p.ceiling_height_m = 10;
    SelfFilter f(m, in, p);
    const auto r = f.process(depth, kW, kH, cam, poses);
    ASSERT_EQ(r.status, FrameStatus::kOk);
    std::size_t expected = 0;
    std::size_t ambiguous = 0;  // within 1 mm of a boundary (float rounding)
    for (int v = 0; v < kH; ++v) {
      for (int u = 0; u < kW; ++u) {
        const double z = 2.0;
        const Eigen::Vector3d pb =
            cam * Eigen::Vector3d((u - in.cx) / in.fx * z, (v - in.cy) / in.fy * z, z);
        const double dist = (pb - Eigen::Vector3d(2.1, 0, 1.0)).norm();
        if (std::abs(dist - 0.25) < 1e-3 || std::abs(dist - 0.28) < 1e-3 ||
            std::abs(pb.z() - floor_m) < 1e-3) {
          ++ambiguous;
          continue;
        }
        expected += dist > 0.25 && dist <= 0.28 && pb.z() > floor_m ? 1U : 0U;
      }
    }
    EXPECT_GT(expected, 1000U);
    EXPECT_LE(std::abs(static_cast<double>(r.robot_left) - static_cast<double>(expected)),
              static_cast<double>(ambiguous))
        << "floor " << floor_m << ": left " << r.robot_left << ", expected " << expected;
    // The band changes nothing about what is removed.
    SelfFilterParams no_band = p;
    no_band.residual_band_m = 0.0;
    SelfFilter g(m, in, no_band);
    const auto rn = g.process(depth, kW, kH, cam, poses);
    EXPECT_EQ(rn.robot_left, 0U);
    EXPECT_EQ(rn.count(PixelClass::kRobot), r.count(PixelClass::kRobot));
    EXPECT_EQ(rn.count(PixelClass::kKept), r.count(PixelClass::kKept));
  }
}

TEST(SelfFilterTest, HeightBandAndGridCells) {
  // Wall at depth 3.05 m (base x = 3.05) seen from height 1 m: points span z from about 0.0 to
  // 2.0 (rows) and y about +-1.7 (columns). No robot geometry in view.
  const robot::RobotModel m = sphere_robot(0.1);
  std::vector<double> q{0.0};
  std::vector<Eigen::Isometry3d> poses(m.link_count());
  ASSERT_TRUE(m.forward_kinematics(q, poses));
  const Eigen::Isometry3d cam = camera_looking_forward(1.0);
  const CameraIntrinsics in{};
  SelfFilterParams p;  // floor 0.05, ceiling 2.0, 0.1 m cells on a 16 m grid
  SelfFilter f(m, in, p);
  std::vector<std::uint16_t> depth(kW * kH, 3050);
  depth[0] = 0;     // one invalid pixel
  depth[1] = 9000;  // one beyond max_depth
  depth[2] = 300;   // one nearer than min_depth
  std::vector<PixelClass> cls(depth.size());
  const auto r = f.process(depth, kW, kH, cam, poses, cls);
  ASSERT_EQ(r.status, FrameStatus::kOk);
  EXPECT_EQ(r.count(PixelClass::kInvalid), 1U);
  EXPECT_EQ(r.count(PixelClass::kOutOfRange), 2U);
  EXPECT_EQ(r.count(PixelClass::kRobot), 0U);
  // Expected classes from the row's height: z = 1 - (v - cy) / fy * 3.05.
  std::size_t floor = 0;
  std::size_t ceiling = 0;
  for (int v = 0; v < kH; ++v) {
    const double z = 1.0 - (v - in.cy) / in.fy * 3.05;
    if (std::abs(z - 0.05) < 1e-4 || std::abs(z - 2.0) < 1e-4) continue;
    const int counted_cols = v == 0 ? kW - 3 : kW;
    if (z <= 0.05) floor += static_cast<std::size_t>(counted_cols);
    if (z >= 2.0) ceiling += static_cast<std::size_t>(counted_cols);
  }
  EXPECT_EQ(r.count(PixelClass::kFloor), floor);
  EXPECT_EQ(r.count(PixelClass::kCeiling), ceiling);
  EXPECT_GT(floor, 0U);
  EXPECT_GT(ceiling, 0U);
  // Every kept point is in a cell of column ix = floor((3.05 + 8) / 0.1) = 110, and the cells
  // together hold them all, with heights inside the band.
  std::uint64_t total = 0;
  for (const DepthCell& c : r.cells) {
    EXPECT_EQ(c.ix, 110);
    EXPECT_GT(c.min_z_m, 0.05F);
    EXPECT_LT(c.max_z_m, 2.0F);
    EXPECT_LE(c.min_z_m, c.max_z_m);
    total += c.count;
  }
  EXPECT_EQ(total, r.count(PixelClass::kKept));
  EXPECT_EQ(r.points.size(), r.count(PixelClass::kKept));
  // y spans +-(320 / 594.21 * 3.05) = +-1.64 m: cells iy 63..96, about 34 cells.
  EXPECT_GE(r.cells.size(), 33U);
  EXPECT_LE(r.cells.size(), 35U);
}

TEST(SelfFilterTest, BadFramesAreDetectedAndCounted) {
  const robot::RobotModel m = sphere_robot(0.1);
  std::vector<Eigen::Isometry3d> poses(m.link_count(), Eigen::Isometry3d::Identity());
  SelfFilter f(m, CameraIntrinsics{}, SelfFilterParams{});
  const Eigen::Isometry3d cam = camera_looking_forward(1.0);
  std::vector<std::uint16_t> depth(kW * kH, 1500);
  EXPECT_EQ(f.process(depth, kW, kH, cam, poses).status, FrameStatus::kOk);
  // The same frame again: a hung camera.
  EXPECT_EQ(f.process(depth, kW, kH, cam, poses).status, FrameStatus::kStuck);
  depth[12345] = 1501;
  EXPECT_EQ(f.process(depth, kW, kH, cam, poses).status, FrameStatus::kOk);
  // Wrong size.
  std::vector<std::uint16_t> small(320 * 240, 1500);
  EXPECT_EQ(f.process(small, 320, 240, cam, poses).status, FrameStatus::kWrongSize);
  EXPECT_EQ(f.process(depth, kH, kW, cam, poses).status, FrameStatus::kWrongSize);
  // All invalid.
  std::vector<std::uint16_t> zeros(kW * kH, 0);
  const auto r = f.process(zeros, kW, kH, cam, poses);
  EXPECT_EQ(r.status, FrameStatus::kAllInvalid);
  EXPECT_EQ(r.count(PixelClass::kInvalid), zeros.size());
  // Link poses that do not match the model.
  depth[0] = 7;
  std::vector<Eigen::Isometry3d> short_poses(1);
  EXPECT_EQ(f.process(depth, kW, kH, cam, short_poses).status, FrameStatus::kBadLinkPoses);
  const FrameCounters& c = f.counters();
  EXPECT_EQ(c.frames, 7U);
  EXPECT_EQ(c.processed, 3U);  // 2 ok + the all-invalid one
  EXPECT_EQ(c.stuck, 1U);
  EXPECT_EQ(c.wrong_size, 2U);
  EXPECT_EQ(c.all_invalid, 1U);
  EXPECT_EQ(c.bad_link_poses, 1U);
}

struct Measured {
  FilterScore score;
  SelfFilterResult result;
};

Measured filter_scene(const demo::DemoScene& s, double padding) {
  SelfFilterParams p;
  p.padding_m = padding;
  SelfFilter f(s.model, s.intrinsics, p);
  std::vector<PixelClass> cls(s.depth.size());
  const auto r = f.process(s.depth, s.intrinsics.width, s.intrinsics.height, s.base_T_camera,
                           s.link_poses, cls);
  EXPECT_EQ(r.status, FrameStatus::kOk);
  return {score_filter(s.truth, cls), r};
}

void report(const char* name, const FilterScore& sc) {
  std::printf(
      "[ measured ] %s: robot pixels %zu, left after filter %zu (%.4f); obstacle pixels "
      "%zu, wrongly removed %zu (%.4f)\n",
      name, sc.robot_pixels, sc.robot_left, sc.robot_left_fraction(), sc.obstacle_pixels,
      sc.obstacle_removed, sc.obstacle_removed_fraction());
}

TEST(SelfFilterSceneTest, DemoArmIsRemovedAndObstaclesKept) {
  // Kinect-like noise (1.5 mm at 1 m, growing with z^2), default padding.
  const demo::DemoScene s = demo::make_demo_scene(0.0015);
  const SelfFilterParams defaults{};
  const Measured d = filter_scene(s, defaults.padding_m);
  report("noisy, default padding", d.score);
  ASSERT_GT(d.score.robot_pixels, 20000U);  // the arm fills a good part of the view
  ASSERT_GT(d.score.obstacle_pixels, 40000U);
  EXPECT_LT(d.score.robot_left_fraction(), 0.005);
  EXPECT_LT(d.score.obstacle_removed_fraction(), 0.005);
  // No robot point reaches the grid: every kept pixel is background or obstacle (or a robot
  // pixel the filter missed, bounded above).
  EXPECT_LE(d.result.count(PixelClass::kRobot),
            d.score.robot_pixels + d.score.obstacle_removed + s.depth.size() / 100);

  // Zero padding: the noise puts about half of the robot's surface points outside the exact
  // geometry, so a large fraction survives. This is why the padding exists.
  const Measured z = filter_scene(s, 0.0);
  report("noisy, zero padding", z.score);
  EXPECT_GT(z.score.robot_left_fraction(), 0.1);
  EXPECT_LT(z.score.obstacle_removed_fraction(), 0.005);
}

// The run-time check's evidence on the demo scene: with the camera pose the frame was rendered
// with, hardly any robot pixel misfits (left in the band outside the padding, or removed off the
// exact surface); with the pose off by 2 cm and 2 deg (the check's target, less than the 4 cm
// padding at the arm's distance, so the paper's count alone stays near 0) a clear share does.
TEST(SelfFilterSceneTest, WrongCameraPoseLeavesRobotPixelsNearTheModel) {
  const demo::DemoScene s = demo::make_demo_scene(0.0015);
  const SelfFilterParams p{};
  const auto fraction_left = [&](const Eigen::Isometry3d& base_T_camera, const char* name) {
    SelfFilter f(s.model, s.intrinsics, p);
    const auto r =
        f.process(s.depth, s.intrinsics.width, s.intrinsics.height, base_T_camera, s.link_poses);
    EXPECT_EQ(r.status, FrameStatus::kOk);
    const double in_view = r.count(PixelClass::kRobot) + r.robot_left;
    const double frac = r.robot_misfit() / in_view;
    std::printf(
        "[ measured ] %s: robot pixels in view %.0f, left in the band %u, removed off the model "
        "%u (misfit %.4f)\n",
        name, in_view, r.robot_left, r.robot_off_model, frac);
    return frac;
  };
  // The daemon's default bound (safety.policy.calibration_check.max_misfit_fraction).
  const double bound = CalibrationCheckParams{}.max_misfit_fraction;
  EXPECT_LT(fraction_left(s.base_T_camera, "true pose"), 0.1 * bound);
  // The mount off by 2 cm along one base axis and 2 deg of heading (yaw) or tilt (about the
  // camera's horizontal axis), each combination: the errors a config's mount can have.
  const double a = 2.0 * std::numbers::pi / 180.0;
  const Eigen::Vector3d camera_right = s.base_T_camera.linear().col(0);
  for (int t = 0; t < 3; ++t) {
    for (const bool tilt : {false, true}) {
      Eigen::Isometry3d wrong = s.base_T_camera;
      wrong.translation() += 0.02 * Eigen::Vector3d::Unit(t);
      wrong.linear() =
          Eigen::AngleAxisd(a, tilt ? camera_right : Eigen::Vector3d::UnitZ()).toRotationMatrix() *
          wrong.linear();
      const std::string name = "2 cm along base " + std::string(1, "xyz"[t]) + ", 2 deg of " +
                               (tilt ? "tilt" : "heading");
      EXPECT_GT(fraction_left(wrong, name.c_str()), 2.0 * bound) << name;
    }
  }
}

TEST(SelfFilterSceneTest, ExactDepthNeedsOnlyTheRoundingAsPadding) {
  const demo::DemoScene s = demo::make_demo_scene(0.0);
  // Depth rounded to millimetres puts about half of the surface points up to 0.5 mm in front of
  // the surface, i.e. outside the exact geometry: zero padding leaves them.
  const Measured z = filter_scene(s, 0.0);
  report("exact, zero padding", z.score);
  EXPECT_GT(z.score.robot_left_fraction(), 0.2);
  // 2 mm of padding covers the rounding (along the ray, 0.5 mm / cos(incidence)).
  const Measured p2 = filter_scene(s, 0.002);
  report("exact, 2 mm padding", p2.score);
  EXPECT_LT(p2.score.robot_left_fraction(), 0.01);
  const Measured d = filter_scene(s, SelfFilterParams{}.padding_m);
  report("exact, default padding", d.score);
  EXPECT_EQ(d.score.robot_left, 0U);
  EXPECT_EQ(d.score.obstacle_removed, 0U);
}

TEST(SelfFilterSceneTest, ObstacleTouchingTheArmLosesOnlyThePaddedPart) {
  // A box right under the gripper: its pixels within the padding of the arm are removed (the
  // price of the padding), every other obstacle pixel is kept.
  demo::DemoScene s = demo::make_demo_scene(0.0);
  const auto& tool = s.link_poses[static_cast<std::size_t>(s.model.link_index("arm_link6"))];
  SimObstacle box;
  box.kind = SimObstacle::Kind::kBox;
  const double top = tool.translation().z() - 0.1;  // 0.1 m below the palm's origin
  box.pose = Eigen::Translation3d(tool.translation().x(), tool.translation().y(), 0.5 * top) *
             Eigen::Isometry3d::Identity();
  box.size = Eigen::Vector3d(0.5, 0.5, top);
  s.obstacles.push_back(box);
  render_depth(s.model, s.link_poses, s.base_T_camera, s.intrinsics, s.obstacles, DepthSimOptions{},
               s.depth, s.truth);
  const double pad = SelfFilterParams{}.padding_m;
  SelfFilterParams p;
  SelfFilter f(s.model, s.intrinsics, p);
  std::vector<PixelClass> cls(s.depth.size());
  ASSERT_EQ(f.process(s.depth, 640, 480, s.base_T_camera, s.link_poses, cls).status,
            FrameStatus::kOk);
  const FilterScore sc = score_filter(s.truth, cls);
  report("box under the gripper, default padding", sc);
  EXPECT_LT(sc.robot_left_fraction(), 0.005);
  // Per obstacle pixel: its distance to the nearest (unpadded) primitive decides. The filter's
  // padded box/cylinder reaches pad * sqrt(3) at its corners, and never less than pad.
  const auto prims = make_primitives(s.model);
  std::size_t near = 0;
  std::size_t far = 0;
  for (int v = 0; v < 480; ++v) {
    for (int u = 0; u < 640; ++u) {
      const auto i = static_cast<std::size_t>(v * 640 + u);
      if (s.truth[i] != TruthLabel::kObstacle || s.depth[i] == 0) continue;
      const double z = s.depth[i] * 0.001;
      const Eigen::Vector3d pc((u - s.intrinsics.cx) / s.intrinsics.fx * z,
                               (v - s.intrinsics.cy) / s.intrinsics.fy * z, z);
      const Eigen::Vector3d pb = s.base_T_camera * pc;
      double dist = std::numeric_limits<double>::infinity();
      for (const auto& prim : prims) {
        const Eigen::Vector3d ps = (s.link_poses[prim.link] * prim.link_T_shape).inverse() * pb;
        dist = std::min(dist, distance_to_primitive(prim, ps));
      }
      const bool removed = cls[i] == PixelClass::kRobot;
      if (dist < pad - 1e-4) {
        ++near;
        ASSERT_TRUE(removed) << "pixel " << u << "," << v << " at " << dist << " m";
      } else if (dist > pad * std::sqrt(3.0) + 1e-4) {
        ++far;
        ASSERT_FALSE(removed) << "pixel " << u << "," << v << " at " << dist << " m";
      }
    }
  }
  EXPECT_GT(near, 100U);  // the box does touch the padding
  EXPECT_GT(far, 50000U);
}

TEST(SelfFilterSceneTest, ProcessDoesNotAllocate) {
  const demo::DemoScene s = demo::make_demo_scene(0.0015);
  SelfFilter f(s.model, s.intrinsics, SelfFilterParams{});
  std::vector<PixelClass> cls(s.depth.size());
  (void)f.process(s.depth, 640, 480, s.base_T_camera, s.link_poses, cls);
  std::vector<std::uint16_t> second = s.depth;
  second[0] ^= 1U;  // not identical, so not rejected as stuck
  safetrack::test::AllocationCounter counter;
  const auto r = f.process(second, 640, 480, s.base_T_camera, s.link_poses, cls);
  EXPECT_EQ(counter.allocations(), 0U);
  EXPECT_EQ(r.status, FrameStatus::kOk);
}

}  // namespace
}  // namespace safetrack::depth
