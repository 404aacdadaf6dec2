#include "camera_setup.hpp"

#include <variant>

#include "safetrack/robot_model/urdf_loader.hpp"

namespace safetrack::tools::calibrate {

Expected<std::vector<ConfigCamera>, std::string> config_cameras(const daemon::Config& config,
                                                                const robot::RobotModel& model,
                                                                const std::string& only) {
  std::vector<ConfigCamera> out;
  for (const daemon::SensorConfig& s : config.sensors) {
    const auto* k = std::get_if<daemon::KinectConfig>(&s.driver);
    if (k == nullptr || (!only.empty() && s.name != only)) continue;
    ConfigCamera c;
    c.name = s.name;
    c.config_mount = {s.mount.x_m, s.mount.y_m, s.mount.z_m, s.mount.yaw_deg, k->pitch_deg, 0.0};
    c.sim = calibration::make_sim_camera(model, c.config_mount, k->camera_intrinsics());
    c.filter = k->filter;
    out.push_back(std::move(c));
  }
  if (out.empty()) {
    return Unexpected{only.empty()
                          ? std::string("the config has no depth camera (type kinect)")
                          : "the config has no depth camera (type kinect) named '" + only + "'"};
  }
  return out;
}

Expected<Subjects, std::string> load_subjects(const std::string& config_path,
                                              const std::string& only) {
  auto config = daemon::load_config(config_path);
  if (!config) {
    std::string text;
    for (const auto& e : config.error()) text += (text.empty() ? "" : "\n") + e.to_string();
    return Unexpected{text};
  }
  if (config->urdf.empty())
    return Unexpected{std::string("the config has no urdf (the arm's model)")};
  auto model = robot::load_urdf_file(config->urdf.string());
  if (!model) return Unexpected{"urdf: " + model.error()};
  auto cameras = config_cameras(*config, *model, only);
  if (!cameras) return Unexpected{cameras.error()};
  return Subjects{std::move(*model), std::move(*cameras)};
}

}  // namespace safetrack::tools::calibrate
