#pragma once
// Draws a picture of the scene: the robot, the simulated world's furniture and people (ground
// truth), and the track trails safetrack reported, all in the robot's frame at the last stamp.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "safetrack/drivers/sim/sim_world.hpp"

namespace safetrack::tools {

struct TrackSample {
  std::uint64_t id{0};
  double t_s{0.0};  ///< since the first sample
  double x_m{0.0};  ///< base frame of its stamp
  double y_m{0.0};
  double vx_mps{0.0};
  double vy_mps{0.0};
  bool moving{false};
  bool confirmed{false};
};

struct SceneSvgOptions {
  double half_extent_m{6.0};  ///< the picture shows [-h, h] around the robot
  double pixels_per_m{60.0};
  std::string title;
  std::string subtitle;  ///< a second line under the title (e.g. the safety commands), if any
};

/// The world (if given) is drawn at scenario time `world_t_s`, in the base frame of that time.
std::string render_scene_svg(const std::vector<TrackSample>& samples, const sim::SimWorld* world,
                             double world_t_s, const SceneSvgOptions& options);

}  // namespace safetrack::tools
