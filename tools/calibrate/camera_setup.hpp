#pragma once
// The depth cameras of a daemon config as simulated calibration subjects: the config's mount and
// kinect.pitch_deg are the simulator's true mount, found on the URDF's pan/tilt chain.
#include <string>
#include <vector>

#include "safetrack/calibration/sim_session.hpp"
#include "safetrack/core/expected.hpp"
#include "safetrack/core/robot_model.hpp"
#include "safetrack/daemon/config.hpp"

namespace safetrack::tools::calibrate {

struct ConfigCamera {
  std::string name;
  calibration::MountPose config_mount;  ///< the config's mount and pitch, roll 0
  calibration::SimCamera sim;
  depth::SelfFilterParams filter;
};

/// The kinect sensors of `config` (only `only` when not empty); error names what is wrong.
Expected<std::vector<ConfigCamera>, std::string> config_cameras(const daemon::Config& config,
                                                                const robot::RobotModel& model,
                                                                const std::string& only);

struct Subjects {
  robot::RobotModel model;
  std::vector<ConfigCamera> cameras;
};

/// Loads the config and its urdf and picks its depth cameras; the error says what is wrong
/// (every config error, one per line).
Expected<Subjects, std::string> load_subjects(const std::string& config_path,
                                              const std::string& only);

}  // namespace safetrack::tools::calibrate
