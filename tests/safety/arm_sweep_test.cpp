// The arm in the safety decision: its links swept along the plan's joint trajectory, and the
// speed of its fastest point (measured from consecutive joint states, or planned) in v_r.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <vector>

#include "alloc_counter.hpp"
#include "safetrack/core/arm_envelope.hpp"
#include "safetrack/core/prediction.hpp"
#include "safetrack/core/robot_model.hpp"
#include "safetrack/core/safety_decision.hpp"
#include "safety_test_support.hpp"

namespace safetrack {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr MonoTimeNs kCycleNs = 50'000'000;

// One joint about z at the base origin carrying a 1 m x 0.2 m x 0.2 m box whose centre is 0.5 m
// along the link's x: an arm that swings in the plane (q = 0 points forward, pi/2 left).
robot::RobotModel swinging_arm(robot::JointType type = robot::JointType::kContinuous) {
  robot::Link base{"base", {}};
  robot::Link arm{"arm", {}};
  robot::CollisionShape box;
  box.origin.translation() = Eigen::Vector3d(0.5, 0.0, 0.0);
  box.geometry = robot::BoxShape{Eigen::Vector3d(1.0, 0.2, 0.2)};
  arm.collisions.push_back(box);
  robot::Joint j;
  j.name = "swing";
  j.type = type;
  j.parent_link = "base";
  j.child_link = "arm";
  j.axis = Eigen::Vector3d::UnitZ();
  j.limits = {-kPi, kPi};
  auto m = robot::RobotModel::create("swinging", {base, arm}, {j});
  EXPECT_TRUE(m) << (m ? "" : m.error());
  return std::move(*m);
}

// The defaults (2 s horizon in 0.1 s steps), room for the one person of these scenes.
PredictionParams prediction_params() {
  PredictionParams p;
  p.max_tracks = 2;
  return p;
}

// The defaults (T_r 0.15 s, a 1 m/s^2, floor 1.6 m/s), with C 0.1 m (C_tot 0.2 m) rather than
// ISO 13855's default for a floor lidar, so that the scenes' distances are about the arm; a
// missing plan is no cause here, so that the arm alone decides.
SafetyDecisionParams decision_params() {
  SafetyDecisionParams p;
  p.intrusion_distance_m = 0.1;
  p.plan_required = false;
  return p;
}

// The base stands still for 3 s (the plan's base poses all at the identity); the arm goes from
// `from` to `to` in `duration_s`, then stays.
struct StandingPlan {
  StandingPlan(double from, double to, double duration_s, bool with_joints = true) {
    for (int i = 0; i <= 30; ++i) {
      const double t = 0.1 * i;
      poses.push_back({t, Pose2D{}});
      joints.push_back(from + (to - from) * std::min(1.0, t / duration_s));
    }
    if (with_joints) index.push_back(0);
  }
  std::vector<PlannedPose> poses;
  std::vector<double> joints;
  std::vector<std::uint16_t> index;
};

struct ArmScene {
  explicit ArmScene(const SafetyDecisionParams& p = decision_params())
      : model(swinging_arm()),
        envelope(model, ArmEnvelopeParams{true, 0.05}),
        predictor(prediction_params(), test::test_grid()),
        decision(p, prediction_params(), {}, &envelope) {}

  void person(double x, double y) {
    const std::array<GridCell, 1> cell{test::cell_at(x, y)};
    predictor.add(test::make_track(42, x, y, 0.0, 0.0, /*moving=*/false), cell);
  }

  /// The arm at `q` (measured at `arm_stamp_ns`, 0: fixed), the base standing, along `plan`.
  const SafetyOutput& decide(double q, MonoTimeNs arm_stamp_ns, const StandingPlan* plan,
                             MonoTimeNs stamp_ns = 0) {
    positions[0] = q;
    SafetyInput in;
    in.stamp_ns = stamp_ns;
    in.tracks = predictor.tracks();
    in.arm_positions = positions;
    in.arm_stamp_ns = arm_stamp_ns;
    if (plan != nullptr) {
      in.plan_available = true;
      in.plan = plan->poses;
      in.plan_joints = plan->index;
      if (!plan->index.empty()) in.plan_joint_positions = plan->joints;
    }
    return decision.decide(in);
  }

  robot::RobotModel model;
  ArmEnvelope envelope;
  Predictor predictor;
  SafetyDecision decision;
  std::array<double, 1> positions{};
};

// A person standing 1.6 m ahead of the base origin (1.2 m ahead of the front edge); the arm
// points left (q = pi/2), inside the separation the person keeps.
constexpr double kPersonX = 1.6;

/// D(0) of the person with the arm held at `q`.
double current_distance_with_arm_at(double q) {
  ArmScene scene;
  scene.person(kPersonX, 0.0);
  const SafetyOutput& out = scene.decide(q, 0, nullptr);
  EXPECT_EQ(out.obstacles.size(), 1U);
  return out.obstacles.empty() ? 0.0 : out.obstacles[0].current_distance_m;
}

TEST(ArmEnvelope, DiscBoundsTheMovedLinkAtItsJointPosition) {
  const robot::RobotModel model = swinging_arm();
  ArmEnvelope envelope(model, ArmEnvelopeParams{true, 0.05});
  ASSERT_EQ(envelope.disc_count(), 1U);  // the base does not move: no disc of its own
  std::array<RobotDisc, 1> discs;
  const std::array<double, 1> swung{kPi / 2};
  ASSERT_TRUE(envelope.compute(swung, discs));
  EXPECT_NEAR(discs[0].centre.x(), 0.0, 1e-12);
  EXPECT_NEAR(discs[0].centre.y(), 0.5, 1e-12);
  EXPECT_NEAR(discs[0].radius_m, std::hypot(0.5, 0.1) + 0.05, 1e-12);
  const std::array<double, 2> wrong_size{0.0, 0.0};
  EXPECT_FALSE(envelope.compute(wrong_size, discs));
  ArmEnvelope disabled(model, ArmEnvelopeParams{false, 0.05});
  EXPECT_EQ(disabled.disc_count(), 0U);
}

// The bound covers the fastest corner of the box (the tip at 1 m, 0.1 m off the axis) and is
// the centre's speed plus w times the padded half diagonal; unusable input gives NaN.
TEST(ArmEnvelope, PointSpeedBoundCoversTheFastestCorner) {
  const robot::RobotModel model = swinging_arm();
  ArmEnvelope envelope(model, ArmEnvelopeParams{true, 0.05});
  const std::array<double, 1> q{0.3};
  const std::array<double, 1> qdot{-2.0};
  const double bound = envelope.point_speed_bound(q, qdot);
  EXPECT_GE(bound, 2.0 * std::hypot(1.0, 0.1));
  const double half_diagonal = 0.5 * std::sqrt(1.0 + 0.04 + 0.04);
  EXPECT_NEAR(bound, 2.0 * 0.5 + 2.0 * (half_diagonal + 0.05), 1e-12);
  const std::array<double, 1> still{0.0};
  EXPECT_EQ(envelope.point_speed_bound(q, still), 0.0);
  const std::array<double, 1> nan{std::nan("")};
  EXPECT_TRUE(std::isnan(envelope.point_speed_bound(q, nan)));
  const std::array<double, 2> wrong_size{0.0, 0.0};
  EXPECT_TRUE(std::isnan(envelope.point_speed_bound(q, wrong_size)));
}

// An arm reaching 0.5 m beyond the front edge brings a standing obstacle 0.5 m closer: the
// decision that was RUN without the arm stops the robot with it.
TEST(ArmSweep, ArmBeyondTheFootprintIsPartOfTheRobot) {
  const double front = decision_params().footprint.front_m;
  ArmScene folded;
  folded.person(front + 0.9, 0.0);
  const SafetyOutput& without = folded.decide(kPi, 0, nullptr);  // pointing back: over the base
  ASSERT_FALSE(without.obstacles.empty());
  const double d_without = without.obstacles[0].current_distance_m;
  EXPECT_EQ(without.decided_command, SafetyCommand::kRun);

  ArmScene reaching;
  reaching.person(front + 0.9, 0.0);
  const SafetyOutput& with = reaching.decide(0.0, 0, nullptr);  // disc reaches x = 1.06
  ASSERT_FALSE(with.obstacles.empty());
  // (the cell centre sits off the axis by up to half a cell, which the round disc feels)
  EXPECT_NEAR(with.obstacles[0].current_distance_m,
              d_without - (std::hypot(0.5, 0.1) + 0.05 + 0.5 - front), 0.01);
  EXPECT_EQ(with.decided_command, SafetyCommand::kProtectiveStop);
}

// The footprint as a polygon gives the distances of the same rectangle, with the arm reaching
// out (its disc counts) and with the arm inside a larger platform (only the platform counts).
TEST(ArmSweep, PolygonFootprintWithTheArmMatchesTheRectangle) {
  const auto distance = [](double half, bool polygon, double q) {
    SafetyDecisionParams p = decision_params();
    p.footprint = {half, half, half, half};
    const std::vector<Eigen::Vector2d> corners{
        {half, half}, {-half, half}, {-half, -half}, {half, -half}};
    const robot::RobotModel model = swinging_arm();
    ArmEnvelope envelope(model, ArmEnvelopeParams{true, 0.05});
    Predictor predictor(prediction_params(), test::test_grid());
    const std::array<GridCell, 1> cell{test::cell_at(kPersonX + 0.6, 0.3)};
    predictor.add(test::make_track(1, kPersonX + 0.6, 0.3, 0.0, 0.0, false), cell);
    SafetyDecision decision(
        p, prediction_params(),
        polygon ? std::span<const Eigen::Vector2d>(corners) : std::span<const Eigen::Vector2d>{},
        &envelope);
    const std::array<double, 1> positions{q};
    SafetyInput in;
    in.tracks = predictor.tracks();
    in.arm_positions = positions;
    return decision.decide(in).obstacles[0].current_distance_m;
  };
  for (const double q : {0.0, 0.3, kPi / 2}) {
    EXPECT_NEAR(distance(0.4, true, q), distance(0.4, false, q), 1e-12) << q;
    EXPECT_NEAR(distance(1.2, true, q), distance(1.2, false, q), 1e-12) << q;
  }
  // Reaching out, the arm is nearer than the small platform; inside the large one it is not.
  EXPECT_LT(distance(0.4, false, 0.0), distance(0.4, false, kPi / 2) - 0.3);
  EXPECT_NEAR(distance(1.2, false, 0.0), distance(1.2, false, kPi / 2), 1e-12);
}

// What the decision said before the arm entered the sweep and v_r: the same hand-over scene
// with the arm held where it is now and standing still is RUN. So the STOP of the next test
// comes from the arm's planned motion alone, which the old decision did not see.
TEST(ArmSweep, HeldArmInTheHandOverSceneIsRun) {
  ArmScene scene;
  scene.person(kPersonX, 0.0);
  const StandingPlan plan(kPi / 2, 0.0, 1.0, /*with_joints=*/false);
  const SafetyOutput& out = scene.decide(kPi / 2, 0, &plan);
  EXPECT_EQ(out.plan_status, PlanStatus::kValid);
  EXPECT_EQ(out.robot_speed_mps, 0.0);
  EXPECT_EQ(out.arm_speed_mps, 0.0);
  EXPECT_EQ(out.decided_command, SafetyCommand::kRun);
  EXPECT_EQ(out.command, SafetyCommand::kRun);
}

// Hand-over: the base stands still, the plan swings the arm from the left (pi/2) to straight
// ahead at the person in 1 s (1.57 rad/s, the tip at about 1.6 m/s). The sweep sees the arm
// come within 0.55 m, and v_r is the arm's fastest point: S_p(1.68 m/s) is about 4.7 m, the
// robot slows to a fifth.
TEST(ArmSweep, HandOverArmMovingTowardAStandingPersonStops) {
  ArmScene scene;
  scene.person(kPersonX, 0.0);
  const StandingPlan plan(kPi / 2, 0.0, 1.0);
  const SafetyOutput& out = scene.decide(kPi / 2, 0, &plan);
  EXPECT_EQ(out.plan_status, PlanStatus::kValid);
  const double half_diagonal = 0.5 * std::sqrt(1.0 + 0.04 + 0.04);
  EXPECT_NEAR(out.arm_speed_mps, kPi / 2 * (0.5 + half_diagonal + 0.05), 1e-9);
  EXPECT_EQ(out.robot_speed_mps, out.arm_speed_mps);  // the base stands
  ASSERT_EQ(out.obstacles.size(), 1U);
  const ObstacleAssessment a = out.obstacles[0];
  EXPECT_NE(out.command, SafetyCommand::kRun);
  EXPECT_LT(out.speed_scale, 0.3);
  // Now the distance of the arm where it is; over the horizon that of the arm at the plan's end
  // (straight ahead, its disc reaching x = 1.06), less the sampling margin (the disc moves
  // 0.08 m per step).
  EXPECT_NEAR(a.current_distance_m, current_distance_with_arm_at(kPi / 2), 1e-9);
  const double at_end = current_distance_with_arm_at(0.0);
  EXPECT_LT(at_end, a.current_distance_m - 0.5);
  EXPECT_NEAR(a.min_distance_m, at_end, 0.05);
  EXPECT_LE(a.min_distance_m, at_end);
}

// The sweep alone, with v_r held small: a slow swing (6 s for pi/2) brings the arm's disc
// closer to the person over the horizon, and the swept distance follows the plan's joints.
TEST(ArmSweep, DiscsFollowThePlansJointPositionsOverTheHorizon) {
  ArmScene scene;
  scene.person(kPersonX, 0.0);
  const StandingPlan held(kPi / 2, 0.0, 6.0, /*with_joints=*/false);
  const double d_held = scene.decide(kPi / 2, 0, &held).obstacles[0].min_distance_m;
  scene.decision.reset();
  const StandingPlan slow(kPi / 2, 0.0, 6.0);
  const SafetyOutput& out = scene.decide(kPi / 2, 0, &slow);
  // At the horizon's end the arm has turned by pi/12 rad/s for horizon_s (the margin: 0.014 m
  // per step).
  const double horizon_s = prediction_params().horizon_s;
  const double at_horizon = current_distance_with_arm_at(kPi / 2 - kPi / 12 * horizon_s);
  EXPECT_NEAR(out.obstacles[0].min_distance_m, at_horizon, 0.01);
  EXPECT_LT(out.obstacles[0].min_distance_m, d_held - 0.2);
  EXPECT_NEAR(out.arm_speed_mps, kPi / 12 * (0.5 + 0.5 * std::sqrt(1.08) + 0.05), 1e-9);
}

// Without a plan the arm's speed comes from consecutive joint states: the first measured
// sample leaves it unknown (fail-safe, joint_state_stale), a moving arm then slows the robot,
// the same arm standing still is RUN again.
TEST(ArmSweep, MeasuredJointSpeedEntersVrWithoutAPlan) {
  ArmScene scene;
  scene.person(kPersonX + 0.6, 0.0);
  const MonoTimeNs t0 = 1'000'000'000;
  const SafetyOutput& first = scene.decide(kPi / 2, t0, nullptr, t0);
  EXPECT_NE(first.fail_safe_causes & kCauseJointStateStale, 0U);
  EXPECT_EQ(first.command, SafetyCommand::kProtectiveStop);

  // 1.57 rad/s toward the person, measured 50 ms apart.
  const SafetyOutput& moving =
      scene.decide(kPi / 2 - 0.05 * kPi / 2, t0 + kCycleNs, nullptr, t0 + kCycleNs);
  EXPECT_EQ(moving.fail_safe_causes, 0U);
  EXPECT_NEAR(moving.arm_speed_mps, kPi / 2 * (0.5 + 0.5 * std::sqrt(1.08) + 0.05), 1e-6);
  EXPECT_NE(moving.decided_command, SafetyCommand::kRun);
  EXPECT_LT(moving.decided_speed_scale, 0.5);

  // The same positions again with a later stamp: the arm stands.
  scene.decision.reset();
  const SafetyOutput& still =
      scene.decide(kPi / 2 - 0.05 * kPi / 2, t0 + 2 * kCycleNs, nullptr, t0 + 2 * kCycleNs);
  EXPECT_EQ(still.arm_speed_mps, 0.0);
  EXPECT_EQ(still.decided_command, SafetyCommand::kRun);
}

// A continuous joint crossing +-pi moves the short way: no spurious speed of 2 pi per sample.
TEST(ArmSweep, ContinuousJointWrapIsNotASpeed) {
  ArmScene scene;
  const MonoTimeNs t0 = 1'000'000'000;
  (void)scene.decide(kPi - 0.01, t0, nullptr, t0);
  const SafetyOutput& out = scene.decide(-kPi + 0.01, t0 + kCycleNs, nullptr, t0 + kCycleNs);
  EXPECT_NEAR(out.arm_speed_mps, 0.02 / 0.05 * (0.5 + 0.5 * std::sqrt(1.08) + 0.05), 1e-6);
}

// Arm positions the model cannot use: the home pose, fail-safe.
TEST(ArmSweep, UnusableArmPositionsFailSafe) {
  ArmScene scene;
  const SafetyOutput& nan = scene.decide(std::nan(""), 0, nullptr);
  EXPECT_NE(nan.fail_safe_causes & kCauseJointStateStale, 0U);
  EXPECT_EQ(nan.command, SafetyCommand::kProtectiveStop);
  SafetyInput in;  // no positions at all for a model with one joint
  EXPECT_NE(scene.decision.decide(in).fail_safe_causes & kCauseJointStateStale, 0U);
}

// Plan joints that do not fit the model reject the plan (never used, and named).
TEST(ArmSweep, MalformedPlanJointsRejectThePlan) {
  ArmScene scene;
  StandingPlan plan(kPi / 2, 0.0, 1.0);
  plan.joints.pop_back();  // a row short
  EXPECT_EQ(scene.decide(kPi / 2, 0, &plan).plan_status, PlanStatus::kJointsMalformed);
  StandingPlan beyond(kPi / 2, 0.0, 1.0);
  beyond.index[0] = 1;  // the model has one joint
  EXPECT_EQ(scene.decide(kPi / 2, 0, &beyond).plan_status, PlanStatus::kJointsMalformed);
  StandingPlan nan(kPi / 2, 0.0, 1.0);
  nan.joints[3] = std::nan("");
  const SafetyOutput& out = scene.decide(kPi / 2, 0, &nan);
  EXPECT_EQ(out.plan_status, PlanStatus::kJointsMalformed);
  EXPECT_TRUE(out.velocity_held);
  EXPECT_EQ(plan_status_name(PlanStatus::kJointsMalformed), "joints_malformed");
}

// The arm swept along the plan and its speeds: no allocation per cycle after the first.
TEST(ArmSweep, DecideWithTheArmDoesNotAllocate) {
  ArmScene scene;
  scene.person(kPersonX, 0.0);
  const StandingPlan plan(kPi / 2, 0.0, 1.0);
  const auto cycle = [&](int i) {
    (void)scene.decide(kPi / 2 - 0.01 * i, kCycleNs * (i + 1), &plan, kCycleNs * (i + 1));
  };
  cycle(0);
  std::size_t allocations = 0;
  {
    test::AllocationCounter counter;
    for (int i = 1; i < 20; ++i) cycle(i);
    allocations = counter.allocations();
  }
  EXPECT_EQ(allocations, 0U);
}

}  // namespace
}  // namespace safetrack
