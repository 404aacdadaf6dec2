#pragma once
// The robot's inputs as the fusion thread uses them: odometry, joint states and the plan. The
// input thread (Daemon::inputs_loop) takes them from DDS, checks what only it can check (joint
// names against the robot model, sizes, clocks) and hands the newest of each through a
// LatestValue; the fusion thread judges staleness against its own cycle stamp, and the safety
// decision checks the plan's geometry (validate_plan).
#include <array>
#include <atomic>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "safetrack/core/pose2d.hpp"
#include "safetrack/core/robot_model.hpp"
#include "safetrack/core/safety_decision.hpp"
#include "safetrack/core/safety_policy.hpp"
#include "safetrack/core/types.hpp"
#include "safetrack/drivers/joint_positions.hpp"
#include "safetrack/ipc/can/can_safety_link.hpp"
#include "safetrack/ipc/dds/messages.hpp"

namespace safetrack::daemon {

struct OdometryInput {
  MonoTimeNs stamp_ns{0};  ///< 0: none yet
  Pose2D pose_odom;
  Twist2D twist_base;
};

/// Plan points one handoff carries (the IDL's MAX_TRAJECTORY_POINTS).
inline constexpr std::size_t kMaxPlanPoints = 1024;
/// Joints per plan point (the IDL's MAX_JOINTS).
inline constexpr std::size_t kMaxPlanJoints = drivers::kMaxJointPositions;
static_assert(kMaxPlanJoints >= ipc::dds::limits::kMaxJoints);

struct PlanPointInput {
  double t_s{0.0};  ///< after PlanInput::stamp_ns [s]
  Pose2D pose_odom;
};

struct PlanInput {
  MonoTimeNs stamp_ns{0};     ///< time of t_s = 0
  MonoTimeNs received_ns{0};  ///< when the input thread took it; 0: none yet
  std::uint64_t plan_id{0};
  bool rejected{false};  ///< malformed: never used, it replaces (cancels) the previous plan
  std::uint32_t count{0};
  std::array<PlanPointInput, kMaxPlanPoints> points{};
  /// Joints the plan names (0 without a robot model: then they are not used), and the robot
  /// model's index of each, in PlannedTrajectory.joint_names order.
  std::uint32_t joint_count{0};
  std::array<std::uint16_t, kMaxPlanJoints> joint_index{};
  /// `count` rows of `joint_count` positions, row k the arm at points[k] [rad or m]: the layout
  /// SafetyInput::plan_joint_positions takes as it is.
  std::array<double, kMaxPlanPoints * kMaxPlanJoints> joint_positions{};
};

/// Why the input thread refused a sample (counted, named in health, logged with details).
enum class InputRejection : std::uint8_t {
  kNone = 0,
  kNotFinite,           ///< NaN or infinite value
  kStampAhead,          ///< stamped in the future: not this host's monotonic clock
  kStampNotIncreasing,  ///< older than or as old as the previous sample
  kUnknownJoint,        ///< a joint name the robot model does not have (or a fixed joint)
  kJointOutOfLimits,    ///< position outside the joint's limits
  kJointCountMismatch,  ///< names and positions of different lengths
  kTooManyPoints,       ///< plan longer than kMaxPlanPoints
  kMalformed,           ///< breaks the message contract (sizes), refused by the DDS reader
};
std::string_view rejection_name(InputRejection why);

/// What the input thread counts per input (relaxed atomics: statistics for health).
struct InputCounters {
  std::atomic<std::uint64_t> received{0};
  std::atomic<std::uint64_t> rejected{0};
  std::atomic<std::uint64_t> dds_errors{0};
  std::atomic<InputRejection> last_rejection{InputRejection::kNone};
  // DDS reader status, polled by the input thread.
  std::atomic<std::uint32_t> matched_writers{0};
  std::atomic<std::uint32_t> incompatible_qos{0};
  std::atomic<std::uint32_t> missed_deadlines{0};
  // Writers of this robot's instance within the reader's writer window (input thread, every
  // poll). More than one: an input conflict, a fail-safe cause. The GUIDs of the first
  // kNamedInputWriters name them in health; a reader may see a half-updated GUID while the set
  // changes (they only name, nothing decides on them).
  static constexpr std::size_t kNamedInputWriters = 4;
  std::atomic<std::uint32_t> writers{0};
  std::atomic<bool> conflict{false};
  std::array<std::array<std::atomic<std::uint64_t>, 2>, kNamedInputWriters> writer_guids{};
};

// Clock: `now_ns` is read after the sample was taken, so an honest sample is never ahead of it;
// one stamped more than `max_lead_ns` (safety.policy.max_stamp_lead_ms) ahead is from another
// clock and refused (kStampAhead). The fusion thread clamps what it takes to its own clock, so a
// lead within the bound never makes a sample look fresher than it is.

/// Checks an odometry sample. `previous_stamp_ns` is the last accepted one.
InputRejection check_odometry(const ipc::dds::OdometryData& sample, MonoTimeNs now_ns,
                              MonoTimeNs previous_stamp_ns, MonoTimeNs max_lead_ns);

/// Joint state -> positions by joint index. `scratch` has room for every joint (kMaxJoints);
/// `out` keeps the values of joints the sample does not name.
/// @param detail set to the offending name or a short reason when rejected.
InputRejection to_joint_positions(const ipc::dds::JointStateSample& sample,
                                  const robot::RobotModel& model, MonoTimeNs now_ns,
                                  MonoTimeNs max_lead_ns,
                                  std::vector<robot::NamedJointPosition>& scratch,
                                  drivers::JointPositions& out, std::string& detail);

/// Plan sample -> PlanInput (odom-frame poses, and the joint trajectory by robot-model joint
/// index when there is a model). Joint names are checked against `model` when there is one;
/// every point must carry one position per joint name. Times and geometry are
/// the decision's to check (validate_plan).
InputRejection to_plan_input(const ipc::dds::PlanSample& sample, const robot::RobotModel* model,
                             MonoTimeNs now_ns, MonoTimeNs max_lead_ns, PlanInput& out,
                             std::string& detail);

/// The plan in the base frame at `now_ns`, with the robot at `robot_odom` (PlannedPose t_s is
/// relative to now). @return the number of poses written (at most out.size()).
std::size_t plan_in_base_frame(const PlanInput& plan, const Pose2D& robot_odom, MonoTimeNs now_ns,
                               std::span<PlannedPose> out);

/// Health lines about the CAN safety link: a bus not error-active, a cycle that sent no frame,
/// and (with `errors_recent`) the error counts.
std::vector<std::string> can_link_messages(std::string_view interface, ipc::can::BusState bus,
                                           ipc::can::SendDecision last_decision,
                                           const ipc::can::LinkCounters& counters,
                                           bool errors_recent);

}  // namespace safetrack::daemon
