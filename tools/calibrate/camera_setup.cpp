#include "camera_setup.hpp"

#include <variant>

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

}  // namespace safetrack::tools::calibrate
