#include "inputs.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

namespace safetrack::daemon {
namespace {

bool finite(const Pose2D& p) {
  return std::isfinite(p.x_m) && std::isfinite(p.y_m) && std::isfinite(p.yaw_rad);
}

}  // namespace

std::string_view rejection_name(InputRejection why) {
  switch (why) {
    case InputRejection::kNone:
      return "none";
    case InputRejection::kNotFinite:
      return "a value is NaN or infinite";
    case InputRejection::kStampAhead:
      return "stamped in the future (not this host's monotonic clock?)";
    case InputRejection::kStampNotIncreasing:
      return "stamp not newer than the previous sample";
    case InputRejection::kUnknownJoint:
      return "unknown joint name";
    case InputRejection::kJointOutOfLimits:
      return "joint position outside its limits";
    case InputRejection::kJointCountMismatch:
      return "a point's joint positions do not match joint_names";
    case InputRejection::kTooManyPoints:
      return "too many points";
    case InputRejection::kMalformed:
      return "malformed message (sizes)";
  }
  return "unknown";
}

InputRejection check_odometry(const ipc::dds::OdometryData& sample, MonoTimeNs now_ns,
                              MonoTimeNs previous_stamp_ns, MonoTimeNs max_lead_ns) {
  const Twist2D& t = sample.twist_base;
  if (!finite(sample.pose_odom) || !std::isfinite(t.vx_mps) || !std::isfinite(t.vy_mps) ||
      !std::isfinite(t.wz_radps)) {
    return InputRejection::kNotFinite;
  }
  if (!admit_stamp(sample.stamp_ns, now_ns, max_lead_ns)) return InputRejection::kStampAhead;
  if (sample.stamp_ns <= previous_stamp_ns) return InputRejection::kStampNotIncreasing;
  return InputRejection::kNone;
}

InputRejection to_joint_positions(const ipc::dds::JointStateSample& sample,
                                  const robot::RobotModel& model, MonoTimeNs now_ns,
                                  MonoTimeNs max_lead_ns,
                                  std::vector<robot::NamedJointPosition>& scratch,
                                  drivers::JointPositions& out, std::string& detail) {
  if (!admit_stamp(sample.stamp_ns(), now_ns, max_lead_ns)) return InputRejection::kStampAhead;
  if (sample.stamp_ns() <= out.stamp_ns) return InputRejection::kStampNotIncreasing;
  const std::span<const double> positions = sample.positions();
  scratch.clear();
  for (std::size_t i = 0; i < sample.size(); ++i) {
    const std::string_view name = sample.name(i);
    const int j = model.joint_index(name);
    if (j < 0 || model.joints()[static_cast<std::size_t>(j)].type == robot::JointType::kFixed) {
      detail = fmt::format("'{}'", name);
      return InputRejection::kUnknownJoint;
    }
    if (!std::isfinite(positions[i])) {
      detail = fmt::format("'{}'", name);
      return InputRejection::kNotFinite;
    }
    scratch.push_back({name, positions[i]});
  }
  const std::size_t joints = std::min(model.joint_count(), drivers::kMaxJointPositions);
  if (auto ok = model.set_positions(scratch, std::span<double>(out.by_joint_index.data(), joints));
      !ok) {
    detail = ok.error();
    return InputRejection::kJointOutOfLimits;
  }
  out.count = static_cast<std::uint32_t>(joints);
  out.stamp_ns = sample.stamp_ns();
  return InputRejection::kNone;
}

InputRejection to_plan_input(const ipc::dds::PlanSample& sample, const robot::RobotModel* model,
                             MonoTimeNs now_ns, MonoTimeNs max_lead_ns, PlanInput& out,
                             std::string& detail) {
  out.stamp_ns = sample.stamp_ns();
  out.plan_id = sample.plan_id();
  out.received_ns = now_ns;
  out.rejected = true;
  out.count = 0;
  out.joint_count = 0;
  if (!admit_stamp(sample.stamp_ns(), now_ns, max_lead_ns)) return InputRejection::kStampAhead;
  if (sample.point_count() > kMaxPlanPoints) {
    detail = fmt::format("{} points, at most {}", sample.point_count(), kMaxPlanPoints);
    return InputRejection::kTooManyPoints;
  }
  if (model != nullptr) {
    for (std::size_t i = 0; i < sample.joint_name_count(); ++i) {
      const std::string_view name = sample.joint_name(i);
      const int j = model->joint_index(name);
      if (j < 0 || model->joints()[static_cast<std::size_t>(j)].type == robot::JointType::kFixed) {
        detail = fmt::format("'{}'", name);
        return InputRejection::kUnknownJoint;
      }
      out.joint_index[i] = static_cast<std::uint16_t>(j);
    }
  }
  // Without a model the names cannot be placed: the decision then holds the arm as it is.
  const std::size_t joints = model != nullptr ? sample.joint_name_count() : 0;
  for (std::size_t k = 0; k < sample.point_count(); ++k) {
    const ipc::dds::TrajectoryPointData p = sample.point(k);
    if (p.joint_positions.size() != sample.joint_name_count()) {
      detail = fmt::format("point {} has {} joint positions for {} joint names", k,
                           p.joint_positions.size(), sample.joint_name_count());
      return InputRejection::kJointCountMismatch;
    }
    if (!std::isfinite(p.time_from_start_s) || !finite(p.base_pose_odom) ||
        std::any_of(p.joint_positions.begin(), p.joint_positions.end(),
                    [](double q) { return !std::isfinite(q); })) {
      detail = fmt::format("point {}", k);
      return InputRejection::kNotFinite;
    }
    out.points[k] = {p.time_from_start_s, p.base_pose_odom};
    std::copy_n(p.joint_positions.begin(), joints, out.joint_positions.begin() + k * joints);
  }
  out.count = static_cast<std::uint32_t>(sample.point_count());
  out.joint_count = static_cast<std::uint32_t>(joints);
  out.rejected = false;
  return InputRejection::kNone;
}

std::size_t plan_in_base_frame(const PlanInput& plan, const Pose2D& robot_odom, MonoTimeNs now_ns,
                               std::span<PlannedPose> out) {
  const Pose2D base_T_odom = inverse(robot_odom);
  // In double: the plan's stamp is any int64 a writer sent, and the int64 difference could
  // overflow (the rounding, at most a microsecond at 9e18 ns, is far below the plan's resolution).
  const double start_s = 1e-9 * (static_cast<double>(plan.stamp_ns) - static_cast<double>(now_ns));
  const std::size_t n = std::min<std::size_t>(plan.count, out.size());
  for (std::size_t k = 0; k < n; ++k) {
    out[k].t_s = start_s + plan.points[k].t_s;
    out[k].pose = compose(base_T_odom, plan.points[k].pose_odom);
  }
  return n;
}

std::vector<std::string> can_link_messages(std::string_view interface, ipc::can::BusState bus,
                                           ipc::can::SendDecision last_decision,
                                           const ipc::can::LinkCounters& counters,
                                           bool errors_recent) {
  std::vector<std::string> out;
  if (bus != ipc::can::BusState::kErrorActive) {
    out.push_back(fmt::format("CAN {}: bus {}{}", interface, ipc::can::to_string(bus),
                              bus == ipc::can::BusState::kBusOff
                                  ? ": no safety frames, the receiver times out to stop"
                                  : ""));
  }
  if (last_decision != ipc::can::SendDecision::kSend) {
    out.push_back(fmt::format("CAN {}: safety frame not sent: {}", interface,
                              ipc::can::to_string(last_decision)));
  }
  if (errors_recent) {
    out.push_back(fmt::format(
        "CAN {}: {} error frames, {} send errors ({} tx queue full, {} link down), {} bus-off "
        "since start",
        interface, counters.error_frames, counters.send_errors, counters.tx_queue_full,
        counters.link_down, counters.bus_off_events));
  }
  return out;
}

}  // namespace safetrack::daemon
