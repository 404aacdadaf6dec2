// URDF loading (drivers/robot_model): the shipped demo robot, and the errors for malformed URDFs,
// missing or broken meshes, unsupported joints, unknown joint names, values urdfdom drops and
// nesting that would overflow its parser.
#include "safetrack/robot_model/urdf_loader.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>

namespace safetrack::robot {
namespace {

const std::string kConfigDir = SAFETRACK_ROBOT_CONFIG_DIR;
const std::string kDemo = kConfigDir + "/demo_manipulator.urdf";

std::string one_link_urdf(const std::string& geometry) {
  return R"(<robot name="r"><link name="base"><collision><geometry>)" + geometry +
         R"(</geometry></collision></link></robot>)";
}

void expect_error(const Expected<RobotModel, std::string>& m, const std::string& needle) {
  ASSERT_FALSE(m.has_value()) << "expected an error containing '" << needle << "'";
  EXPECT_NE(m.error().find(needle), std::string::npos) << m.error();
}

TEST(UrdfLoaderTest, DemoRobotLoads) {
  const auto m = load_urdf_file(kDemo);
  ASSERT_TRUE(m.has_value()) << m.error();
  EXPECT_EQ(m->name(), "safetrack_demo_manipulator");
  EXPECT_EQ(m->links()[m->root_link()].name, "base_link");
  int counts[4] = {0, 0, 0, 0};
  for (const auto& j : m->joints()) ++counts[static_cast<int>(j.type)];
  EXPECT_EQ(counts[static_cast<int>(JointType::kFixed)], 5);       // 2 lidars, 2 optical, arm base
  EXPECT_EQ(counts[static_cast<int>(JointType::kRevolute)], 9);    // arm 1-5, 2 x pan/tilt
  EXPECT_EQ(counts[static_cast<int>(JointType::kContinuous)], 1);  // arm_joint6
  EXPECT_EQ(counts[static_cast<int>(JointType::kPrismatic)], 1);   // gripper finger
  // The STL palm: a hexagonal prism of circumradius 0.045 m, 0.06 m high, 24 triangles.
  const auto& palm = m->links()[static_cast<std::size_t>(m->link_index("arm_link6"))];
  ASSERT_EQ(palm.collisions.size(), 1U);
  const auto* mesh = std::get_if<MeshShape>(&palm.collisions[0].geometry);
  ASSERT_NE(mesh, nullptr);
  EXPECT_EQ(mesh->triangle_count(), 24U);
  EXPECT_NEAR(mesh->aabb_max.x(), 0.045F, 1e-6F);
  EXPECT_NEAR(mesh->aabb_min.x(), -0.045F, 1e-6F);
  EXPECT_NEAR(mesh->aabb_max.y(), 0.045F * std::sqrt(3.0F) / 2.0F, 1e-6F);
  EXPECT_NEAR(mesh->aabb_min.z(), 0.0F, 1e-6F);
  EXPECT_NEAR(mesh->aabb_max.z(), 0.06F, 1e-6F);
  const auto& limits = m->joints()[static_cast<std::size_t>(m->joint_index("arm_joint3"))].limits;
  EXPECT_DOUBLE_EQ(limits.lower, -2.6);
  EXPECT_DOUBLE_EQ(limits.upper, 2.6);
}

TEST(UrdfLoaderTest, DemoLidarsAreAtOppositeCorners) {
  const auto m = load_urdf_file(kDemo);
  ASSERT_TRUE(m.has_value()) << m.error();
  const auto poses = m->forward_kinematics(std::span<const NamedJointPosition>{});
  ASSERT_TRUE(poses.has_value());
  struct Expect {
    const char* link;
    double x, y, z, yaw_deg;
  };
  for (const Expect e : {Expect{"lidar_front_left_link", 0.4, 0.3, 0.2, 45.0},
                         Expect{"lidar_rear_right_link", -0.4, -0.3, 0.2, -135.0}}) {
    const auto& p = (*poses)[static_cast<std::size_t>(m->link_index(e.link))];
    EXPECT_NEAR(p.translation().x(), e.x, 1e-9) << e.link;
    EXPECT_NEAR(p.translation().y(), e.y, 1e-9) << e.link;
    EXPECT_NEAR(p.translation().z(), e.z, 1e-9) << e.link;
    const Eigen::Vector3d fwd = p.linear() * Eigen::Vector3d::UnitX();
    EXPECT_NEAR(std::atan2(fwd.y(), fwd.x()) * 180.0 / std::numbers::pi, e.yaw_deg, 1e-6);
    EXPECT_NEAR(fwd.z(), 0.0, 1e-9);
  }
}

TEST(UrdfLoaderTest, DemoCameraOpticalFrameLooksBackwards) {
  const auto m = load_urdf_file(kDemo);
  ASSERT_TRUE(m.has_value()) << m.error();
  const auto poses = m->forward_kinematics(std::span<const NamedJointPosition>{});
  ASSERT_TRUE(poses.has_value());
  const auto& cam =
      (*poses)[static_cast<std::size_t>(m->link_index("camera_rear_left_optical_frame"))];
  // Pan 0, tilt 0: optical z (viewing direction) horizontal at yaw 150 deg, optical y down.
  const Eigen::Vector3d view = cam.linear() * Eigen::Vector3d::UnitZ();
  EXPECT_NEAR(std::atan2(view.y(), view.x()) * 180.0 / std::numbers::pi, 150.0, 1e-6);
  EXPECT_NEAR(view.z(), 0.0, 1e-9);
  EXPECT_NEAR((cam.linear() * Eigen::Vector3d::UnitY()).z(), -1.0, 1e-9);
  // Position: mount (-0.35, 0.22, 0.45) + 0.1 up (tilt) + (0.035, 0, 0.04) in the yawed frame.
  const double c = std::cos(150.0 * std::numbers::pi / 180.0);
  const double s = std::sin(150.0 * std::numbers::pi / 180.0);
  EXPECT_NEAR(cam.translation().x(), -0.35 + 0.035 * c, 1e-9);
  EXPECT_NEAR(cam.translation().y(), 0.22 + 0.035 * s, 1e-9);
  EXPECT_NEAR(cam.translation().z(), 0.45 + 0.1 + 0.04, 1e-9);
  // Tilting down by 0.3 rad lowers the view direction by 0.3 rad.
  const std::vector<NamedJointPosition> q{{"camera_rear_left_tilt_joint", 0.3}};
  const auto tilted = m->forward_kinematics(q);
  ASSERT_TRUE(tilted.has_value()) << tilted.error();
  const auto& cam2 =
      (*tilted)[static_cast<std::size_t>(m->link_index("camera_rear_left_optical_frame"))];
  EXPECT_NEAR((cam2.linear() * Eigen::Vector3d::UnitZ()).z(), -std::sin(0.3), 1e-9);
}

TEST(UrdfLoaderTest, UnknownJointNameIsAnError) {
  const auto m = load_urdf_file(kDemo);
  ASSERT_TRUE(m.has_value()) << m.error();
  const std::vector<NamedJointPosition> q{{"arm_joint1", 0.1}, {"arm_joint7", 0.2}};
  const auto p = m->forward_kinematics(q);
  ASSERT_FALSE(p.has_value());
  EXPECT_NE(p.error().find("unknown joint 'arm_joint7'"), std::string::npos) << p.error();
}

TEST(UrdfLoaderTest, MalformedXmlIsAnError) {
  expect_error(load_urdf_string("<robot name=\"r\"><link name=\"base\">", "."), "malformed URDF");
  expect_error(load_urdf_string("this is not xml", "."), "malformed URDF");
  expect_error(load_urdf_string("", "."), "malformed URDF");
}

TEST(UrdfLoaderTest, StructuralErrorsAreReported) {
  // A joint whose child link does not exist.
  expect_error(load_urdf_string(R"(<robot name="r"><link name="a"/>
      <joint name="j" type="revolute"><parent link="a"/><child link="ghost"/>
      <limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>)",
                                "."),
               "malformed URDF");
  // A revolute joint without limits is invalid URDF.
  expect_error(load_urdf_string(R"(<robot name="r"><link name="a"/><link name="b"/>
      <joint name="j" type="revolute"><parent link="a"/><child link="b"/></joint></robot>)",
                                "."),
               "malformed URDF");
  // A box with a negative edge.
  expect_error(load_urdf_string(one_link_urdf(R"(<box size="1 -1 1"/>)"), "."),
               "box size must be three positive numbers");
}

// A collision number urdfdom cannot parse makes it drop the element (and the link's shape) but
// still return a model: refused, naming the value and the link.
TEST(UrdfLoaderTest, UnparsableCollisionNumberIsRefused) {
  for (const std::string radius : {"nan", "abc", "0,06", "inf"}) {
    SCOPED_TRACE(radius);
    const std::string sphere = "<sphere radius=\"" + radius + "\"/>";
    const std::string cylinder = "<cylinder radius=\"" + radius + "\" length=\"0.2\"/>";
    for (const std::string& geometry : {sphere, cylinder}) {
      const auto m = load_urdf_string(one_link_urdf(geometry), ".");
      expect_error(m, "malformed URDF");
      expect_error(m, "radius [" + radius + "] is not a valid float");
      expect_error(m, "Link [base]");
    }
  }
  // The same link with a valid radius keeps its shape.
  const auto ok = load_urdf_string(one_link_urdf(R"(<sphere radius="0.06"/>)"), ".");
  ASSERT_TRUE(ok.has_value()) << ok.error();
  ASSERT_EQ(ok->links().size(), 1U);
  EXPECT_EQ(ok->links()[0].collisions.size(), 1U);
}

// A mesh scaled by 0 would shrink the link to nothing.
TEST(UrdfLoaderTest, ZeroMeshScaleIsRefused) {
  expect_error(load_urdf_string(one_link_urdf(R"(<mesh filename=")" + kConfigDir +
                                              R"(/meshes/gripper_palm.stl" scale="1 0 1"/>)"),
                                "."),
               "link 'base': <collision> 1: <mesh scale> must be three positive finite numbers");
}

// A deeply nested document is refused before urdfdom's recursive parser sees it (it crashed
// with SIGSEGV at 50,000 levels); the error names the element and its line.
TEST(UrdfLoaderTest, DeepNestingIsRefusedNotACrash) {
  std::string xml = "<robot name=\"r\"><link name=\"a\"/>\n";
  for (int i = 0; i < 50000; ++i) xml += "<x>";
  for (int i = 0; i < 50000; ++i) xml += "</x>";
  xml += "</robot>";
  const auto m = load_urdf_string(xml, ".");
  expect_error(m, "malformed URDF: element <x> at line 2 is nested 65 deep");
  // An ordinary URDF's depth passes.
  EXPECT_TRUE(load_urdf_file(kDemo).has_value());
}

// Malformed XML names its line.
TEST(UrdfLoaderTest, MalformedXmlNamesTheLine) {
  expect_error(load_urdf_string("<robot name=\"r\">\n<link name=\"a\">\n</robot>", "."),
               "mismatched tag at line 3");
}

TEST(UrdfLoaderTest, FloatingJointIsUnsupported) {
  expect_error(load_urdf_string(R"(<robot name="r"><link name="a"/><link name="b"/>
      <joint name="free" type="floating"><parent link="a"/><child link="b"/></joint></robot>)",
                                "."),
               "joint 'free': unsupported joint type");
}

TEST(UrdfLoaderTest, MissingMeshIsAnError) {
  const auto m =
      load_urdf_string(one_link_urdf(R"(<mesh filename="meshes/no_such.stl"/>)"), kConfigDir);
  expect_error(m, "mesh file not found");
  expect_error(m, "meshes/no_such.stl");
  expect_error(m, "link 'base'");
}

TEST(UrdfLoaderTest, BrokenMeshIsAnError) {
  const auto dir =
      std::filesystem::temp_directory_path() /
      ("safetrack_urdf_test_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()));
  std::filesystem::create_directories(dir);
  {
    std::ofstream f(dir / "broken.stl", std::ios::binary);
    f << "solid broken\n  facet normal 0 0 1\n    outer loop\n      vertex 0 0\n";
  }
  const auto m = load_urdf_string(one_link_urdf(R"(<mesh filename="broken.stl"/>)"), dir.string());
  std::filesystem::remove_all(dir);
  ASSERT_FALSE(m.has_value());
  EXPECT_NE(m.error().find("broken.stl"), std::string::npos) << m.error();
}

TEST(UrdfLoaderTest, PackageUrlsAndScale) {
  UrdfLoadOptions opt;
  opt.package_dirs["demo_robot"] = kConfigDir;
  const auto m = load_urdf_string(
      one_link_urdf(
          R"(<mesh filename="package://demo_robot/meshes/gripper_palm.stl" scale="2 1 0.5"/>)"),
      "/nonexistent", opt);
  ASSERT_TRUE(m.has_value()) << m.error();
  const auto& mesh = std::get<MeshShape>(m->links()[0].collisions[0].geometry);
  EXPECT_NEAR(mesh.aabb_max.x(), 0.09F, 1e-6F);  // 0.045 x 2
  EXPECT_NEAR(mesh.aabb_max.z(), 0.03F, 1e-6F);  // 0.06 x 0.5
  expect_error(load_urdf_string(
                   one_link_urdf(R"(<mesh filename="package://other/meshes/gripper_palm.stl"/>)"),
                   "/nonexistent", opt),
               "package 'other'");
}

TEST(UrdfLoaderTest, MissingFileIsAnError) {
  expect_error(load_urdf_file(kConfigDir + "/no_such_robot.urdf"), "cannot open URDF file");
}

}  // namespace
}  // namespace safetrack::robot
