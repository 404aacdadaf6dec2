#pragma once
// The manipulator's joint positions as the DDS input thread hands them to the threads that need
// the arm's pose (each depth camera's self-filter and close-range distance, and the fusion
// thread's staleness check), through one LatestValue each.
#include <array>
#include <cstddef>
#include <cstdint>

#include "safetrack/core/types.hpp"
#include "safetrack/ipc/latest_value.hpp"

namespace safetrack::drivers {

/// Joints a robot model may have for the joint-state input (the IDL's MAX_JOINTS).
inline constexpr std::size_t kMaxJointPositions = 64;

struct JointPositions {
  MonoTimeNs stamp_ns{0};  ///< measurement time (host monotonic); 0: none received yet
  std::uint32_t count{0};  ///< entries used: the robot model's joint_count()
  /// Position of each joint by robot-model joint index [rad or m]; fixed joints hold 0. Joints a
  /// message did not name keep their previous value (initially 0, the home pose).
  std::array<double, kMaxJointPositions> by_joint_index{};
};

using JointPositionsInput = ipc::LatestValue<JointPositions>;

}  // namespace safetrack::drivers
