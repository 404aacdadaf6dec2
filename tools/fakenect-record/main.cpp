// safetrack-fakenect-record --config FILE [--seconds S] [--scenario NAME | --box .. --cylinder ..]
//
// For every sensor of type kinect with a replay_path in a daemon config, renders the depth
// frames that camera would see (its mount, pitch_deg and intrinsics; the robot of the config's
// urdf at its home pose, as the driver assumes; the floor; the obstacles) with
// safetrack_depth_sim, Kinect-like noise drawn anew per frame (so no frame looks stuck), and
// writes them as a fakenect recording into replay_path (relative to the working directory, like
// the daemon): S seconds, frames 1/rate_hz apart.
//
// Obstacles: the built-in simulator's scenario (default: the config's simulation.scenario) with
// the world as it is at each frame's time from scenario time 0 (circles become upright
// cylinders, boxes boxes), moved into the base frame of the simulated robot. Or, with --box
// x,y,z,sx,sy,sz[,yaw_deg] (centre, edges) and --cylinder x,y,z,diameter,height (centre), each
// repeatable: a static scene in the base frame.
#include <CLI/CLI.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "safetrack/daemon/config.hpp"
#include "safetrack/depth/depth_sim.hpp"
#include "safetrack/depth/kinect_camera.hpp"
#include "safetrack/drivers/kinect/kinect_driver.hpp"
#include "safetrack/drivers/sim/sim_world.hpp"
#include "safetrack/robot_model/urdf_loader.hpp"

namespace {

using namespace safetrack;

std::vector<double> numbers(const std::string& text) {
  std::vector<double> out;
  std::stringstream in(text);
  for (std::string item; std::getline(in, item, ',');) out.push_back(std::stod(item));
  return out;
}

depth::SimObstacle box(double x, double y, double z, double sx, double sy, double sz,
                       double yaw_deg) {
  depth::SimObstacle o;
  o.kind = depth::SimObstacle::Kind::kBox;
  o.pose = Eigen::Translation3d(x, y, z) *
           Eigen::AngleAxisd(yaw_deg * M_PI / 180.0, Eigen::Vector3d::UnitZ());
  o.size = Eigen::Vector3d(sx, sy, sz);
  return o;
}

depth::SimObstacle cylinder(double x, double y, double z, double d, double h) {
  depth::SimObstacle o;
  o.kind = depth::SimObstacle::Kind::kCylinder;
  o.pose = Eigen::Translation3d(x, y, z) * Eigen::Isometry3d::Identity();
  o.size = Eigen::Vector3d(d, d, h);
  return o;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"safetrack-fakenect-record: fakenect recordings of simulated depth frames"};
  std::string config_path;
  double seconds = 2.0;
  std::string scenario;
  double noise = 0.0015;
  std::vector<std::string> boxes;
  std::vector<std::string> cylinders;
  app.add_option("--config", config_path, "daemon config naming the kinect sensors")->required();
  app.add_option("--seconds", seconds, "length of each recording (the replay loops) [s]")
      ->capture_default_str()
      ->check(CLI::Range(0.01, 120.0));
  app.add_option("--scenario", scenario,
                 "simulator scenario to render (default: the config's simulation.scenario)");
  app.add_option("--noise", noise, "depth noise sigma at 1 m [m]")->capture_default_str();
  app.add_option("--box", boxes, "x,y,z,sx,sy,sz[,yaw_deg]: a box (base frame, centre, edges)");
  app.add_option("--cylinder", cylinders, "x,y,z,diameter,height: an upright cylinder");
  CLI11_PARSE(app, argc, argv);

  std::vector<depth::SimObstacle> obstacles;
  try {
    for (const auto& b : boxes) {
      const auto v = numbers(b);
      if (v.size() != 6 && v.size() != 7) throw std::invalid_argument("--box needs 6 or 7 values");
      obstacles.push_back(box(v[0], v[1], v[2], v[3], v[4], v[5], v.size() == 7 ? v[6] : 0.0));
    }
    for (const auto& c : cylinders) {
      const auto v = numbers(c);
      if (v.size() != 5) throw std::invalid_argument("--cylinder needs 5 values");
      obstacles.push_back(cylinder(v[0], v[1], v[2], v[3], v[4]));
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "safetrack-fakenect-record: %s\n", e.what());
    return 2;
  }
  auto config = daemon::load_config(config_path);
  if (!config) {
    for (const auto& e : config.error()) std::fprintf(stderr, "%s\n", e.to_string().c_str());
    return 2;
  }
  std::optional<sim::SimWorld> world;
  if (boxes.empty() && cylinders.empty()) {
    if (scenario.empty() && config->simulation) {
      scenario = std::string(enum_name(config->simulation->scenario));
    }
    if (scenario.empty()) {
      std::fprintf(stderr,
                   "safetrack-fakenect-record: no obstacles: give --scenario, --box or "
                   "--cylinder\n");
      return 2;
    }
    auto w = sim::SimWorld::from_scenario(scenario);
    if (!w) {
      std::fprintf(stderr, "safetrack-fakenect-record: %s\n", w.error().c_str());
      return 2;
    }
    world.emplace(std::move(*w));
  }
  std::vector<sim::Shape> shapes;
  /// The obstacles at scenario time t in the base frame.
  const auto obstacles_at = [&](double t) {
    if (!world) return obstacles;
    std::vector<depth::SimObstacle> out;
    const Pose2D robot = world->robot_pose(t);
    const Eigen::Isometry3d base_T_world =
        (Eigen::Translation3d(robot.x_m, robot.y_m, 0.0) *
         Eigen::AngleAxisd(robot.yaw_rad, Eigen::Vector3d::UnitZ()))
            .inverse();
    world->shapes_at(t, shapes);
    for (const sim::Shape& s : shapes) {
      const double h = s.z_max_m - s.z_min_m;
      if (h <= 0.0) continue;
      const double zc = 0.5 * (s.z_min_m + s.z_max_m);
      depth::SimObstacle o = s.kind == sim::Shape::Kind::kCircle
                                 ? cylinder(s.cx_m, s.cy_m, zc, 2.0 * s.radius_m, h)
                                 : box(s.cx_m, s.cy_m, zc, 2.0 * s.half_x_m, 2.0 * s.half_y_m, h,
                                       s.yaw_rad * 180.0 / M_PI);
      o.pose = base_T_world * o.pose;
      out.push_back(o);
    }
    return out;
  };
  if (config->urdf.empty()) {
    std::fprintf(stderr, "safetrack-fakenect-record: the config has no urdf\n");
    return 2;
  }
  auto model = robot::load_urdf_file(config->urdf.string());
  if (!model) {
    std::fprintf(stderr, "safetrack-fakenect-record: %s\n", model.error().c_str());
    return 2;
  }
  std::vector<Eigen::Isometry3d> link_poses(model->link_count());
  model->forward_kinematics(model->zero_positions(), link_poses);

  int written = 0;
  for (const daemon::SensorConfig& s : config->sensors) {
    const auto* k = std::get_if<daemon::KinectConfig>(&s.driver);
    if (k == nullptr || k->replay_path.empty()) continue;
    const drivers::SensorMount mount{s.mount.x_m, s.mount.y_m, s.mount.z_m,
                                     s.mount.yaw_deg * M_PI / 180.0};
    const Eigen::Isometry3d base_T_camera =
        drivers::kinect::base_T_optical(mount, k->pitch_deg * M_PI / 180.0);
    const depth::CameraIntrinsics intrinsics = k->camera_intrinsics();
    const auto n = static_cast<std::size_t>(intrinsics.width * intrinsics.height);
    const int frames = std::max(1, static_cast<int>(std::lround(seconds * s.rate_hz)));
    std::vector<std::vector<std::uint16_t>> depth_frames(static_cast<std::size_t>(frames));
    std::vector<depth::TruthLabel> labels(n);
    for (int f = 0; f < frames; ++f) {
      depth::DepthSimOptions opt;
      opt.noise_sigma_1m = noise;
      opt.seed = static_cast<std::uint32_t>(1000 * written + f + 1);
      depth_frames[static_cast<std::size_t>(f)].assign(n, 0);
      const auto scene = obstacles_at(f / s.rate_hz);
      depth::render_depth(*model, link_poses, base_T_camera, intrinsics, scene, opt,
                          depth_frames[static_cast<std::size_t>(f)], labels);
    }
    if (auto st = depth::write_fakenect_recording(k->replay_path, depth_frames, 1.0 / s.rate_hz);
        !st) {
      std::fprintf(stderr, "safetrack-fakenect-record: %s\n", st.error().c_str());
      return 1;
    }
    std::printf("%s: %d frames -> %s\n", s.name.c_str(), frames, k->replay_path.c_str());
    ++written;
  }
  if (written == 0) {
    std::fprintf(stderr, "safetrack-fakenect-record: no kinect sensor with a replay_path\n");
    return 2;
  }
  return 0;
}
