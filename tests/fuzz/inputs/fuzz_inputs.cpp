// Fuzz target of the DDS input validation of safetrackd's input thread (daemon/safetrackd/
// inputs.cpp): check_odometry, to_joint_positions and to_plan_input on samples built from the
// fuzz bytes (any stamp, any double bit pattern, joint names of the shipped robot model or
// arbitrary), then plan_in_base_frame on what was accepted, as inputs_loop and the fusion thread
// use them. `now` is drawn from [0, 2^62) ns: the host's monotonic clock, never near overflow.
//
// Properties: no crash or undefined behaviour; an accepted sample is finite, newer than the
// previous one and not stamped more than 1 s ahead; an accepted joint state leaves every joint
// position finite and within its limits; a refused plan is marked rejected with no points, an
// accepted one carries exactly the sample's points; a plan time in the base frame is a number.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "fuzz_check.hpp"
#include "fuzz_reader.hpp"
#include "fuzz_robot.hpp"
#include "inputs.hpp"

namespace {

namespace d = safetrack::daemon;
namespace dds = safetrack::ipc::dds;
namespace robot = safetrack::robot;
using safetrack::MonoTimeNs;
using safetrack::fuzz::Reader;

constexpr MonoTimeNs kLoosestLeadNs = 1'000'000'000;  // the bound may only get tighter
/// The accepted lead the checks are run with (the default of safety.policy.max_stamp_lead_ms).
constexpr MonoTimeNs kLeadNs = 5'000'000;

const robot::RobotModel& model() {
  return safetrack::fuzz::shipped_robot();
}

bool finite(const safetrack::Pose2D& p) {
  return std::isfinite(p.x_m) && std::isfinite(p.y_m) && std::isfinite(p.yaw_rad);
}

// A joint name: most often one of the model's (movable or fixed), else arbitrary text.
std::string joint_name(Reader& in) {
  const std::uint8_t pick = in.byte();
  if (pick < 200 && model().joint_count() > 0) {
    return model().joints()[pick % model().joint_count()].name;
  }
  return std::string(in.text(70));
}

safetrack::Pose2D pose(Reader& in) {
  return {in.real(), in.real(), in.real()};
}

safetrack::Pose2D odometry(Reader& in, MonoTimeNs now_ns) {
  dds::OdometryData odo;
  odo.stamp_ns = in.value<MonoTimeNs>();
  odo.pose_odom = pose(in);
  odo.twist_base = {in.real(), in.real(), in.real()};
  const auto previous = in.value<MonoTimeNs>();
  const d::InputRejection why = d::check_odometry(odo, now_ns, previous, kLeadNs);
  (void)d::rejection_name(why);
  if (why != d::InputRejection::kNone) return {};
  SAFETRACK_FUZZ_CHECK(finite(odo.pose_odom));
  SAFETRACK_FUZZ_CHECK(std::isfinite(odo.twist_base.vx_mps) &&
                       std::isfinite(odo.twist_base.vy_mps) &&
                       std::isfinite(odo.twist_base.wz_radps));
  SAFETRACK_FUZZ_CHECK(odo.stamp_ns > previous);
  SAFETRACK_FUZZ_CHECK(odo.stamp_ns <= now_ns + kLoosestLeadNs);
  return odo.pose_odom;
}

void joint_states(Reader& in, MonoTimeNs now_ns) {
  static dds::JointStateSample sample;
  static std::vector<robot::NamedJointPosition> scratch;
  scratch.reserve(dds::limits::kMaxJoints);
  sample.clear();
  sample.set_stamp(in.value<MonoTimeNs>());
  const std::size_t n = in.byte() % 70;
  for (std::size_t i = 0; i < n; ++i) {
    const std::string name = joint_name(in);
    (void)sample.add_joint(name, in.real());
  }
  safetrack::drivers::JointPositions out;
  out.stamp_ns = in.value<MonoTimeNs>();
  std::string detail;
  const d::InputRejection why =
      d::to_joint_positions(sample, model(), now_ns, kLeadNs, scratch, out, detail);
  if (why != d::InputRejection::kNone) return;
  SAFETRACK_FUZZ_CHECK(out.stamp_ns == sample.stamp_ns());
  SAFETRACK_FUZZ_CHECK(sample.stamp_ns() <= now_ns + kLoosestLeadNs);
  SAFETRACK_FUZZ_CHECK(out.count == model().joint_count());
  for (std::size_t j = 0; j < out.count; ++j) {
    const double q = out.by_joint_index[j];
    const robot::Joint& joint = model().joints()[j];
    SAFETRACK_FUZZ_CHECK(std::isfinite(q));
    if (joint.type == robot::JointType::kRevolute || joint.type == robot::JointType::kPrismatic) {
      SAFETRACK_FUZZ_CHECK(q >= joint.limits.lower - 1e-9 && q <= joint.limits.upper + 1e-9);
    }
  }
}

void plan(Reader& in, MonoTimeNs now_ns, const safetrack::Pose2D& robot_odom) {
  static dds::PlanSample sample(64, 8);
  static d::PlanInput out;
  static std::vector<safetrack::PlannedPose> base(d::kMaxPlanPoints);
  sample.clear();
  sample.set_stamp(in.value<MonoTimeNs>());
  sample.set_plan_id(in.value<std::uint64_t>());
  const std::size_t names = in.byte() % 10;
  for (std::size_t i = 0; i < names; ++i) (void)sample.add_joint_name(joint_name(in));
  const std::size_t points = in.byte() % 70;
  std::vector<double> q;
  for (std::size_t k = 0; k < points && !in.done(); ++k) {
    dds::TrajectoryPointData p;
    p.time_from_start_s = in.real();
    p.base_pose_odom = pose(in);
    q.assign(in.byte() % 10, 0.0);
    for (double& v : q) v = in.real();
    p.joint_positions = q;
    (void)sample.add_point(p);
  }
  const robot::RobotModel* m = (in.byte() & 1U) != 0 ? &model() : nullptr;
  std::string detail;
  const d::InputRejection why = d::to_plan_input(sample, m, now_ns, kLeadNs, out, detail);
  SAFETRACK_FUZZ_CHECK(out.plan_id == sample.plan_id());
  if (why != d::InputRejection::kNone) {
    SAFETRACK_FUZZ_CHECK(out.rejected && out.count == 0);
    return;
  }
  SAFETRACK_FUZZ_CHECK(!out.rejected);
  SAFETRACK_FUZZ_CHECK(out.count == sample.point_count());
  SAFETRACK_FUZZ_CHECK(sample.stamp_ns() <= now_ns + kLoosestLeadNs);
  for (std::size_t k = 0; k < out.count; ++k) {
    SAFETRACK_FUZZ_CHECK(std::isfinite(out.points[k].t_s) && finite(out.points[k].pose_odom));
  }
  // The fusion thread, some time later.
  const MonoTimeNs later = now_ns + static_cast<MonoTimeNs>(in.value<std::uint32_t>());
  const std::size_t n = d::plan_in_base_frame(out, robot_odom, later, base);
  SAFETRACK_FUZZ_CHECK(n == out.count);
  // Huge poses may overflow to infinity in the base frame (validate_plan refuses those), but a
  // plan time is never NaN.
  for (std::size_t k = 0; k < n; ++k) SAFETRACK_FUZZ_CHECK(!std::isnan(base[k].t_s));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  Reader in(data, size);
  const MonoTimeNs now_ns = static_cast<MonoTimeNs>(in.value<std::uint64_t>() >> 2);
  const safetrack::Pose2D robot_odom = odometry(in, now_ns);
  joint_states(in, now_ns);
  plan(in, now_ns, robot_odom);
  return 0;
}
