#pragma once
// The shipped robot model (config/robot/demo_manipulator.urdf, path from the build:
// SAFETRACK_FUZZ_URDF), loaded once per fuzz process; targets that need joints and links use it.
#include "fuzz_check.hpp"
#include "safetrack/robot_model/urdf_loader.hpp"

namespace safetrack::fuzz {

inline const robot::RobotModel& shipped_robot() {
  static const robot::RobotModel model = [] {
    auto loaded = robot::load_urdf_file(SAFETRACK_FUZZ_URDF);
    if (!loaded) invariant_failed(loaded.error().c_str(), __FILE__, __LINE__);
    return *std::move(loaded);
  }();
  return model;
}

}  // namespace safetrack::fuzz
