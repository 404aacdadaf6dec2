// The daemon's input checks (daemon/safetrackd/inputs.hpp): what the input thread refuses before
// the fusion thread sees a sample, the plan's change of frame, and the CAN health lines. The
// same code runs end to end over DDS in tests/integration/robot_inputs_test.cpp.
#include "inputs.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include "safetrack/robot_model/urdf_loader.hpp"

namespace safetrack::daemon {
namespace {

constexpr MonoTimeNs kNow = 100'000'000'000;
/// The shipped safety.policy.max_stamp_lead_ms.
const MonoTimeNs kLead = max_stamp_lead_ns(SafetyPolicyParams{});
constexpr MonoTimeNs kMs = 1'000'000;

robot::RobotModel demo_model() {
  auto m = robot::load_urdf_file(SAFETRACK_SOURCE_DIR "/config/robot/demo_manipulator.urdf");
  EXPECT_TRUE(m) << (m ? "" : m.error());
  return std::move(*m);
}

TEST(OdometryCheck, RefusesNonFiniteFutureAndRepeatedStamps) {
  ipc::dds::OdometryData o;
  o.stamp_ns = kNow - 1'000'000;
  EXPECT_EQ(check_odometry(o, kNow, 0, kLead), InputRejection::kNone);
  EXPECT_EQ(check_odometry(o, kNow, o.stamp_ns, kLead), InputRejection::kStampNotIncreasing);
  o.twist_base.wz_radps = std::nan("");
  EXPECT_EQ(check_odometry(o, kNow, 0, kLead), InputRejection::kNotFinite);
  o.twist_base.wz_radps = 0.0;
  o.stamp_ns = kNow + 2'000 * kMs;  // e.g. CLOCK_REALTIME stamps
  EXPECT_EQ(check_odometry(o, kNow, 0, kLead), InputRejection::kStampAhead);
}

// Item 11: the accepted lead is the configured few milliseconds, not a second; a 100 ms lead
// (accepted before, and then fresh for 100 ms more than its deadline) is refused.
TEST(OdometryCheck, TheAcceptedLeadIsTightAndConfigurable) {
  EXPECT_LE(kLead, 10 * kMs) << "the shipped bound is a few milliseconds";
  ipc::dds::OdometryData o;
  o.stamp_ns = kNow + kLead;
  EXPECT_EQ(check_odometry(o, kNow, 0, kLead), InputRejection::kNone);
  o.stamp_ns = kNow + kLead + 1;
  EXPECT_EQ(check_odometry(o, kNow, 0, kLead), InputRejection::kStampAhead);
  o.stamp_ns = kNow + 100 * kMs;
  EXPECT_EQ(check_odometry(o, kNow, 0, kLead), InputRejection::kStampAhead);
  EXPECT_EQ(check_odometry(o, kNow, 0, 100 * kMs), InputRejection::kNone);
  // A stamp near the end of the clock's range cannot wrap the comparison into acceptance.
  o.stamp_ns = std::numeric_limits<MonoTimeNs>::max();
  EXPECT_EQ(check_odometry(o, kNow, 0, kLead), InputRejection::kStampAhead);
}

struct JointStates : ::testing::Test {
  robot::RobotModel model = demo_model();
  std::vector<robot::NamedJointPosition> scratch;
  drivers::JointPositions positions;
  std::string detail;
  ipc::dds::JointStateSample sample;

  JointStates() {
    scratch.reserve(ipc::dds::limits::kMaxJoints);
    positions.count = static_cast<std::uint32_t>(model.joint_count());
  }
  InputRejection convert() {
    return to_joint_positions(sample, model, kNow, kLead, scratch, positions, detail);
  }
  double position(std::string_view joint) const {
    return positions.by_joint_index[static_cast<std::size_t>(model.joint_index(joint))];
  }
};

TEST_F(JointStates, NamedJointsMoveAndOthersKeepTheirValue) {
  sample.set_stamp(kNow - 10);
  ASSERT_TRUE(sample.add_joint("arm_joint1", 0.5));
  ASSERT_TRUE(sample.add_joint("arm_joint2", -0.25));
  ASSERT_EQ(convert(), InputRejection::kNone) << detail;
  EXPECT_EQ(positions.stamp_ns, kNow - 10);
  EXPECT_EQ(position("arm_joint1"), 0.5);
  EXPECT_EQ(position("arm_joint2"), -0.25);
  sample.clear();
  sample.set_stamp(kNow - 5);
  ASSERT_TRUE(sample.add_joint("arm_joint2", 0.1));
  ASSERT_EQ(convert(), InputRejection::kNone) << detail;
  EXPECT_EQ(position("arm_joint1"), 0.5);  // not named: kept
  EXPECT_EQ(position("arm_joint2"), 0.1);
}

TEST_F(JointStates, UnknownFixedNonFiniteAndOutOfLimitJointsAreRefusedWithoutEffect) {
  const auto refused = [&](std::string_view joint, double q, InputRejection expected) {
    sample.clear();
    sample.set_stamp(kNow - 1);
    ASSERT_TRUE(sample.add_joint(joint, q));
    const drivers::JointPositions before = positions;
    EXPECT_EQ(convert(), expected) << joint;
    EXPECT_EQ(positions.stamp_ns, before.stamp_ns) << joint;
    EXPECT_EQ(positions.by_joint_index, before.by_joint_index) << joint;
    EXPECT_FALSE(detail.empty()) << joint;
    detail.clear();
  };
  refused("no_such_joint", 0.0, InputRejection::kUnknownJoint);
  refused("arm_base_joint", 0.0, InputRejection::kUnknownJoint);  // fixed
  refused("arm_joint1", std::nan(""), InputRejection::kNotFinite);
  refused("arm_joint2", 100.0, InputRejection::kJointOutOfLimits);
}

TEST_F(JointStates, StampAheadBeyondTheLeadIsRefused) {
  sample.set_stamp(kNow + 100 * kMs);
  ASSERT_TRUE(sample.add_joint("arm_joint1", 0.1));
  EXPECT_EQ(convert(), InputRejection::kStampAhead);
  EXPECT_EQ(positions.stamp_ns, 0);
}

TEST_F(JointStates, OlderStampIsRefused) {
  sample.set_stamp(kNow);
  ASSERT_TRUE(sample.add_joint("arm_joint1", 0.1));
  ASSERT_EQ(convert(), InputRejection::kNone);
  EXPECT_EQ(convert(), InputRejection::kStampNotIncreasing);
}

struct Plans : ::testing::Test {
  robot::RobotModel model = demo_model();
  ipc::dds::PlanSample sample{32, 4};
  PlanInput out;
  std::string detail;

  void add(double t, Pose2D pose, std::vector<double> joints) {
    ipc::dds::TrajectoryPointData p;
    p.time_from_start_s = t;
    p.base_pose_odom = pose;
    p.joint_positions = joints;
    ASSERT_TRUE(sample.add_point(p));
  }
};

TEST_F(Plans, ValidPlanIsCopied) {
  sample.set_stamp(kNow);
  sample.set_plan_id(7);
  ASSERT_TRUE(sample.add_joint_name("arm_joint1"));
  add(0.0, {0.0, 0.0, 0.0}, {0.0});
  add(0.5, {0.1, 0.0, 0.0}, {0.1});
  ASSERT_EQ(to_plan_input(sample, &model, kNow, kLead, out, detail), InputRejection::kNone)
      << detail;
  EXPECT_FALSE(out.rejected);
  EXPECT_EQ(out.plan_id, 7U);
  ASSERT_EQ(out.count, 2U);
  EXPECT_EQ(out.points[1].t_s, 0.5);
  EXPECT_EQ(out.points[1].pose_odom.x_m, 0.1);
  EXPECT_EQ(out.received_ns, kNow);
}

// The plan's joints reach the decision by robot-model joint index, row by point, in the layout
// SafetyInput::plan_joint_positions takes; without a model they are not placed (not used).
TEST_F(Plans, JointTrajectoryIsKeptByJointIndex) {
  sample.set_stamp(kNow);
  ASSERT_TRUE(sample.add_joint_name("arm_joint2"));
  ASSERT_TRUE(sample.add_joint_name("arm_joint1"));
  add(0.0, {}, {0.2, 0.1});
  add(0.5, {}, {0.4, 0.3});
  ASSERT_EQ(to_plan_input(sample, &model, kNow, kLead, out, detail), InputRejection::kNone)
      << detail;
  ASSERT_EQ(out.joint_count, 2U);
  EXPECT_EQ(out.joint_index[0], model.joint_index("arm_joint2"));
  EXPECT_EQ(out.joint_index[1], model.joint_index("arm_joint1"));
  EXPECT_EQ(out.joint_positions[0], 0.2);
  EXPECT_EQ(out.joint_positions[1], 0.1);
  EXPECT_EQ(out.joint_positions[2], 0.4);
  EXPECT_EQ(out.joint_positions[3], 0.3);
  ASSERT_EQ(to_plan_input(sample, nullptr, kNow, kLead, out, detail), InputRejection::kNone)
      << detail;
  EXPECT_EQ(out.joint_count, 0U);
  EXPECT_EQ(out.count, 2U);
}

TEST_F(Plans, MalformedPlansAreMarkedRejected) {
  const auto expect = [&](InputRejection why) {
    EXPECT_EQ(to_plan_input(sample, &model, kNow, kLead, out, detail), why);
    EXPECT_TRUE(out.rejected);
    EXPECT_EQ(out.count, 0U);
    sample.clear();
    detail.clear();
  };
  sample.set_stamp(kNow);
  ASSERT_TRUE(sample.add_joint_name("no_such_joint"));
  add(0.0, {}, {0.0});
  expect(InputRejection::kUnknownJoint);

  ASSERT_TRUE(sample.add_joint_name("arm_joint1"));
  ASSERT_TRUE(sample.add_joint_name("arm_joint2"));
  add(0.0, {}, {0.0});  // one position for two names
  expect(InputRejection::kJointCountMismatch);

  ASSERT_TRUE(sample.add_joint_name("arm_joint1"));
  add(0.0, {0.0, std::nan(""), 0.0}, {0.0});
  expect(InputRejection::kNotFinite);

  sample.set_stamp(kNow + 100 * kMs);
  add(0.0, {}, {});
  expect(InputRejection::kStampAhead);
}

TEST(PlanFrame, PosesAreExpressedInTheCurrentBaseFrameAndTimesFromNow) {
  PlanInput plan;
  plan.stamp_ns = kNow - 200'000'000;  // started 0.2 s ago
  plan.count = 2;
  plan.points[0] = {0.0, {1.0, 0.0, std::numbers::pi / 2}};
  plan.points[1] = {1.0, {1.0, 1.0, std::numbers::pi / 2}};
  std::vector<PlannedPose> out(4);
  // The robot stands at (1, 0) facing +y in the odom frame.
  ASSERT_EQ(plan_in_base_frame(plan, {1.0, 0.0, std::numbers::pi / 2}, kNow, out), 2U);
  EXPECT_NEAR(out[0].t_s, -0.2, 1e-12);
  EXPECT_NEAR(out[0].pose.x_m, 0.0, 1e-12);
  EXPECT_NEAR(out[1].t_s, 0.8, 1e-12);
  EXPECT_NEAR(out[1].pose.x_m, 1.0, 1e-12);  // 1 m ahead of the robot
  EXPECT_NEAR(out[1].pose.y_m, 0.0, 1e-12);
  EXPECT_NEAR(out[1].pose.yaw_rad, 0.0, 1e-12);
}

// A plan stamped by another clock far in the past (any int64 passes the input thread's
// stamp-ahead check) is far in the past here too: the stamp difference must not overflow and wrap
// into a plan 292 years ahead (UBSan reports it on tests/fuzz/inputs/crashes/plan-stamp-int64-min).
TEST(PlanFrame, StampFarInThePastStaysInThePast) {
  PlanInput plan;
  plan.stamp_ns = std::numeric_limits<MonoTimeNs>::min();
  plan.count = 1;
  plan.points[0] = {0.5, {1.0, 0.0, 0.0}};
  std::vector<PlannedPose> out(1);
  ASSERT_EQ(plan_in_base_frame(plan, {}, kNow, out), 1U);
  EXPECT_LT(out[0].t_s, -9e9);  // INT64_MIN ns is about -9.22e9 s
  EXPECT_NEAR(out[0].pose.x_m, 1.0, 1e-12);
}

TEST(CanHealth, NamesBusStateSilenceAndRecentErrors) {
  using ipc::can::BusState;
  using ipc::can::SendDecision;
  ipc::can::LinkCounters c;
  EXPECT_TRUE(
      can_link_messages("can0", BusState::kErrorActive, SendDecision::kSend, c, false).empty());
  c.error_frames = 3;
  c.bus_off_events = 1;
  const auto m = can_link_messages("can0", BusState::kBusOff, SendDecision::kBusOff, c, true);
  ASSERT_EQ(m.size(), 3U);
  EXPECT_NE(m[0].find("bus bus_off"), std::string::npos) << m[0];
  EXPECT_NE(m[1].find("not sent"), std::string::npos) << m[1];
  EXPECT_NE(m[2].find("3 error frames"), std::string::npos) << m[2];
}

}  // namespace
}  // namespace safetrack::daemon
