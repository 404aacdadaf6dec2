#include "safetrack/replay/replay_cli.hpp"

#include <cstdio>
#include <numbers>

#include "echo_json.hpp"

namespace safetrack::replay {

void add_replay_options(CLI::App& app, ReplayOptions& opt, const std::string& bag_flag,
                        bool bag_required) {
  app.add_option(bag_flag, opt.bag, "ROS 1 bag")->required(bag_required)->check(CLI::ExistingFile);
  app.add_option("--scan-topic", opt.scan_topic, "sensor_msgs/LaserScan topic");
  app.add_option("--odom-topic", opt.odom_topic,
                 "nav_msgs/Odometry topic (the base motion); \"none\": the robot is taken as "
                 "still");
  app.add_option("--config", opt.config,
                 "safetrackd's YAML (fusion block, first SICK/Hokuyo sensor's preprocessing and "
                 "mount); default: the daemon's defaults")
      ->check(CLI::ExistingFile);
  app.add_flag("--mount-from-tf", opt.mount_from_tf,
               "the lidar's position and heading from the bag's /tf and /tf_static (base frame -> "
               "the scan's frame_id); its height above the floor stays the configured one");
  app.add_option("--mount", opt.mount, "the lidar mount in the base frame: X_M Y_M Z_M YAW_DEG")
      ->expected(4);
  app.add_option("--base-frame", opt.base_frame, "the robot base frame in /tf");
}

Expected<LoadedReplay, std::string> load_setup(const ReplayOptions& opt,
                                               const std::string& ground_truth_topic) {
  LoadedReplay out;
  daemon::Config config;
  if (!opt.config.empty()) {
    auto c = daemon::load_config(opt.config);
    if (!c) {
      std::string text = opt.config + ":";
      for (const auto& e : c.error()) text += "\n  " + e.to_string();
      return Unexpected{text};
    }
    config = std::move(*c);
  }
  out.setup = setup_from_config(config);
  BagTopics topics;
  topics.scan = opt.scan_topic;
  topics.odometry = opt.odom_topic == "none" ? std::string() : opt.odom_topic;
  topics.ground_truth = ground_truth_topic;
  auto bag = read_bag(opt.bag, topics);
  if (!bag) return Unexpected{bag.error()};
  out.bag = std::move(*bag);
  if (out.bag.scans.empty()) return Unexpected{"no decodable scan on " + opt.scan_topic};
  out.scan_frame = out.bag.scans.front().msg.header.frame_id;
  if (opt.mount_from_tf && opt.mount.size() == 4) {
    return Unexpected{std::string("give one of --mount-from-tf and --mount")};
  }
  if (opt.mount_from_tf) {
    auto m = lookup_mount(out.bag.transforms, opt.base_frame, out.scan_frame);
    if (!m) return Unexpected{m.error()};
    // Position and heading from /tf. The height stays the configured one (0.2 m by default):
    // safetrack's z is the height above the floor, and a base_link is rarely on the floor
    // (REP 105 puts base_footprint there), so the /tf height says nothing about the floor.
    out.setup.mount.x_m = m->x_m;
    out.setup.mount.y_m = m->y_m;
    out.setup.mount.yaw_rad = m->yaw_rad;
  } else if (opt.mount.size() == 4) {
    out.setup.mount = {opt.mount[0], opt.mount[1], opt.mount[2],
                       opt.mount[3] * std::numbers::pi / 180.0};
  }
  return out;
}

Expected<ReplayStats, std::string> run_fast_to(const LoadedReplay& loaded, std::ostream& out) {
  return replay_fast(loaded.bag, loaded.setup, [&](const ipc::dds::TracksSample& s) {
    out << tools::echo::to_json(s).dump() << '\n';
  });
}

int fail(const std::string& message, const char* program) {
  std::fprintf(stderr, "%s: %s\n", program, message.c_str());
  return 2;
}

}  // namespace safetrack::replay
