// Safety decision: ISO/TS 15066 separation, crossing vs parallel people, the stationary
// comparison, hysteresis, fail-safe causes, plan validation, and the hot-path rule.
#include "safetrack/core/safety_decision.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <optional>
#include <span>
#include <vector>

#include "alloc_counter.hpp"
#include "safety_test_support.hpp"

namespace safetrack {
namespace {

using test::cell_at;
using test::make_track;
using test::test_grid;

constexpr MonoTimeNs kCycleNs = 50'000'000;
constexpr double kRobotSpeed = 0.3;

PredictionParams prediction_params() {
  PredictionParams p;
  p.max_tracks = 8;
  p.max_shape_cells = 64;
  return p;
}

SafetyDecisionParams decision_params() {
  SafetyDecisionParams p;        // defaults: T_r 0.15 s, a 1 m/s^2, floor 1.6 m/s
  p.intrusion_distance_m = 0.1;  // C_tot 0.2 m: the hand-computed figures below
  p.release_hold_s = 0.5;
  return p;
}

// A straight-line plan at kRobotSpeed, 3 s long.
std::vector<PlannedPose> straight_plan() {
  std::vector<PlannedPose> plan;
  for (int i = 0; i <= 30; ++i) {
    const double t = 0.1 * i;
    plan.push_back({t, {kRobotSpeed * t, 0.0, 0.0}});
  }
  return plan;
}

struct Scene {
  Scene(const SafetyDecisionParams& p = decision_params())
      : predictor(prediction_params(), test_grid()),
        decision(p, prediction_params()),
        plan(straight_plan()) {}

  const SafetyOutput& run(MonoTimeNs stamp, std::uint32_t causes = 0,
                          std::optional<double> close_range = std::nullopt) {
    SafetyInput in;
    in.stamp_ns = stamp;
    in.tracks = predictor.tracks();
    in.plan_available = true;
    in.plan = plan;
    in.velocity = {kRobotSpeed, 0.0, 0.0};
    in.fail_safe_causes = causes;
    if (close_range) in.close_range = {true, *close_range};
    in.occupied = {cells, cell_radius_m};
    return decision.decide(in);
  }

  void person(double x, double y, double vx, double vy, bool moving = true) {
    const std::array<GridCell, 1> cell{cell_at(x, y)};
    predictor.add(make_track(42, x, y, vx, vy, moving), cell);
  }

  Predictor predictor;
  SafetyDecision decision;
  std::vector<PlannedPose> plan;
  std::vector<Eigen::Vector2d> cells;  ///< raw occupied cell centres, base frame
  double cell_radius_m{0.0};
};

// A person walking in the world while the robot drives at kRobotSpeed along x (it does not obey
// the commands, so the person keeps closing in). Returns the decided commands per cycle.
struct Walk {
  std::vector<SafetyCommand> commands;
  std::optional<double> first_slow_s;
  std::optional<double> first_stop_s;
  std::optional<double> first_not_run_s;
};

Walk walk(double x0, double y0, double vx, double vy, double duration_s,
          const SafetyDecisionParams& params = decision_params(), double stop_at_y = -1e9) {
  Scene scene(params);
  Walk w;
  for (int i = 0; 0.05 * i <= duration_s; ++i) {
    const double t = 0.05 * i;
    double px = x0 + vx * t;
    double py = y0 + vy * t;
    bool moving = true;
    if (vy < 0.0 && py <= stop_at_y) {  // the person stops in the robot's path
      py = stop_at_y;
      px = x0;
      moving = false;
    }
    scene.predictor.clear();
    scene.person(px - kRobotSpeed * t, py, moving ? vx : 0.0, moving ? vy : 0.0, moving);
    const SafetyOutput& out = scene.run(i * kCycleNs);
    w.commands.push_back(out.decided_command);
    if (out.decided_command != SafetyCommand::kRun && !w.first_not_run_s) w.first_not_run_s = t;
    if (out.decided_command == SafetyCommand::kSlow && !w.first_slow_s) w.first_slow_s = t;
    if (out.decided_command == SafetyCommand::kProtectiveStop && !w.first_stop_s) {
      w.first_stop_s = t;
    }
  }
  return w;
}

TEST(SeparationDistance, MatchesHandComputedValue) {
  const SafetyDecisionParams p = decision_params();
  // v_r 1 m/s, v_h 1.6 m/s, T_r 0.15 s, a 1 m/s^2, C + Z_d + Z_r = 0.2 m:
  // S_h = 1.6 (0.15 + 1) = 1.84, S_r = 0.15, S_s = 0.5 -> 2.69 m.
  EXPECT_NEAR(protective_separation_m(p, 1.0, 1.6), 2.69, 1e-12);
  EXPECT_NEAR(protective_separation_m(p, 0.0, 1.6), 1.6 * 0.15 + 0.2, 1e-12);
  // The inverse gives back the speed.
  EXPECT_NEAR(max_robot_speed_mps(p, 2.69, 1.6), 1.0, 1e-12);
  EXPECT_LT(max_robot_speed_mps(p, 0.3, 1.6), 0.0);  // below v_h T_r + C_tot: no speed
}

TEST(SeparationDistance, MatchesTheReferenceExample) {
  // safety-can-dds.md: v_h 1.6, a 1, C_tot 0.2, T_r 50 ms -> 0.39 / 0.83 / 1.21 m/s at 1 / 2 / 3 m.
  SafetyDecisionParams p = decision_params();
  p.reaction_time_s = 0.05;
  p.robot_reaction_time_s = 0.0;
  EXPECT_NEAR(max_robot_speed_mps(p, 1.0, 1.6), 0.39, 0.005);
  EXPECT_NEAR(max_robot_speed_mps(p, 2.0, 1.6), 0.83, 0.005);
  EXPECT_NEAR(max_robot_speed_mps(p, 3.0, 1.6), 1.21, 0.005);
  p.reaction_time_s = 0.2;  // -> 0.25 / 0.69 / 1.06
  EXPECT_NEAR(max_robot_speed_mps(p, 1.0, 1.6), 0.25, 0.005);
  EXPECT_NEAR(max_robot_speed_mps(p, 2.0, 1.6), 0.69, 0.005);
  EXPECT_NEAR(max_robot_speed_mps(p, 3.0, 1.6), 1.06, 0.005);
}

// The sensors' detection delay (an obstacle that just missed a beam is measured one scan period
// later) is part of T_r, like safetrack's and the controller's reaction.
TEST(SeparationDistance, DetectionDelayIsPartOfTheReactionTime) {
  SafetyDecisionParams p = decision_params();
  const double without = protective_separation_m(p, 1.0, 1.6);
  p.detection_time_s = 1.0 / 15.0;
  // (v_h + v_r) * 1/15 s more: 2.6 m/s * 66.7 ms = 0.173 m.
  EXPECT_NEAR(protective_separation_m(p, 1.0, 1.6) - without, 2.6 / 15.0, 1e-12);
  SafetyDecisionParams same = decision_params();
  same.reaction_time_s += 1.0 / 15.0;
  EXPECT_NEAR(max_robot_speed_mps(p, 2.0, 1.6), max_robot_speed_mps(same, 2.0, 1.6), 1e-12);
}

// A jogger (2 m/s) crossing onto the robot's straight path, stopping in it.
TEST(SafetyDecision, CrossingPersonGivesSlowThenStop) {
  const Walk w = walk(1.45, 6.0, 0.0, -2.0, 4.0, decision_params(), 0.0);
  ASSERT_TRUE(w.first_slow_s.has_value());
  ASSERT_TRUE(w.first_stop_s.has_value());
  EXPECT_LT(*w.first_slow_s, *w.first_stop_s);
  EXPECT_EQ(*w.first_not_run_s, *w.first_slow_s);
  EXPECT_EQ(w.commands.front(), SafetyCommand::kRun);
  EXPECT_EQ(w.commands.back(), SafetyCommand::kProtectiveStop);
}

TEST(SafetyDecision, PersonWalkingParallelAtTwoMetresNeverSlows) {
  const Walk w = walk(-4.0, 2.0, 2.0, 0.0, 4.0);
  EXPECT_FALSE(w.first_not_run_s.has_value());
  EXPECT_EQ(w.commands.size(), 81U);
  // Not vacuous: the same walk 1.2 m beside the robot does slow it.
  EXPECT_TRUE(walk(-4.0, 1.2, 2.0, 0.0, 4.0).first_slow_s.has_value());
}

TEST(SafetyDecision, AssumingStationaryObstaclesReactsLaterToTheCrossingPerson) {
  SafetyDecisionParams stationary = decision_params();
  stationary.assume_stationary = true;
  const Walk predicted = walk(1.45, 6.0, 0.0, -2.0, 4.0, decision_params(), 0.0);
  const Walk held = walk(1.45, 6.0, 0.0, -2.0, 4.0, stationary, 0.0);
  ASSERT_TRUE(predicted.first_not_run_s.has_value());
  ASSERT_TRUE(held.first_not_run_s.has_value());  // it stops in the path: seen at last
  EXPECT_LT(*predicted.first_not_run_s, *held.first_not_run_s);
  ASSERT_TRUE(predicted.first_stop_s.has_value());
  if (held.first_stop_s) {
    EXPECT_LE(*predicted.first_stop_s, *held.first_stop_s);
  }
}

TEST(SafetyDecision, ObstacleAheadHasTimeToCollisionAndDistances) {
  SafetyDecisionParams p = decision_params();
  Scene scene(p);
  // Standing box 1.05 m ahead (cell centre): gap to the front edge 0.65 m less its radius.
  scene.person(1.05, 0.05, 0.0, 0.0, false);
  const SafetyOutput& out = scene.run(0);
  ASSERT_EQ(out.obstacles.size(), 1U);
  const ObstacleAssessment& a = out.obstacles[0];
  const double radius = 2.0 * 0.05 + 0.5 * std::sqrt(2.0) * 0.1;
  EXPECT_NEAR(a.current_distance_m, 1.05 - 0.4 - radius, 1e-9);
  EXPECT_NEAR(out.min_stationary_distance_m, a.current_distance_m, 1e-12);
  EXPECT_LT(out.min_stationary_swept_distance_m, a.current_distance_m);
  // Closing at 0.3 m/s over 0.48 m: first sample at or below zero near 1.6 s.
  EXPECT_GE(a.time_to_collision_s, 1.4);
  EXPECT_LE(a.time_to_collision_s, 1.6 + 1e-9);
  EXPECT_EQ(a.min_distance_m, 0.0);
  EXPECT_NE(out.decided_command, SafetyCommand::kRun);
  EXPECT_TRUE(out.has_reason);
  EXPECT_EQ(out.reason.track_id, 42U);

  // The same box beside the path: no collision.
  scene.predictor.clear();
  scene.person(1.05, 1.55, 0.0, 0.0, false);
  const SafetyOutput& beside = scene.run(kCycleNs);
  EXPECT_TRUE(std::isinf(beside.obstacles[0].time_to_collision_s));
  EXPECT_GT(beside.obstacles[0].min_distance_m, 0.9);
}

TEST(SafetyDecision, TrackWithoutPredictionIsDecidedAsInContact) {
  Scene scene;
  const std::array<PredictedTrack, 1> unknown{PredictedTrack{}};
  SafetyInput in;
  in.tracks = unknown;
  in.plan_available = true;
  in.plan = scene.plan;
  in.velocity = {kRobotSpeed, 0.0, 0.0};
  EXPECT_EQ(scene.decision.decide(in).decided_command, SafetyCommand::kProtectiveStop);
}

// The polygon path gives what the closed-form rectangle gives, for the same outline.
TEST(SafetyDecision, PolygonFootprintMatchesTheRectangle) {
  Scene scene;
  scene.person(1.05, 0.55, -0.5, 0.0);
  scene.person(-1.25, -0.95, 0.0, 1.0);
  scene.person(0.15, 0.25, 0.0, 0.0, false);  // inside the footprint
  const std::array<Eigen::Vector2d, 4> outline{
      {{0.4, 0.3}, {-0.4, 0.3}, {-0.4, -0.3}, {0.4, -0.3}}};
  SafetyDecision polygon(decision_params(), prediction_params(), outline);
  SafetyInput in;
  in.tracks = scene.predictor.tracks();
  in.plan_available = true;
  in.plan = scene.plan;
  in.velocity = {kRobotSpeed, 0.0, 0.0};
  const std::span<const ObstacleAssessment> rectangle = scene.decision.decide(in).obstacles;
  const std::vector<ObstacleAssessment> expected(rectangle.begin(), rectangle.end());
  const SafetyOutput& out = polygon.decide(in);
  ASSERT_EQ(out.obstacles.size(), 3U);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_NEAR(out.obstacles[i].current_distance_m, expected[i].current_distance_m, 1e-12);
    EXPECT_NEAR(out.obstacles[i].min_distance_m, expected[i].min_distance_m, 1e-12);
    EXPECT_EQ(out.obstacles[i].time_to_collision_s, expected[i].time_to_collision_s);
  }
  EXPECT_EQ(out.obstacles[2].current_distance_m, 0.0);
  EXPECT_GT(out.obstacles[0].current_distance_m, 0.0);
}

TEST(SafetyDecision, CloseRangeDistanceIsDecidedLikeAStationaryObstacle) {
  Scene scene;
  EXPECT_EQ(scene.run(0, 0, 5.0).decided_command, SafetyCommand::kRun);
  const SafetyOutput& out = scene.run(kCycleNs, 0, 0.3);
  EXPECT_EQ(out.decided_command, SafetyCommand::kProtectiveStop);
  EXPECT_TRUE(out.reason.close_range);
  EXPECT_NEAR(out.min_stationary_distance_m, 0.3, 1e-12);
}

// Hysteresis, driven by the close-range distance. S_p(0.3 m/s, 1.6 m/s) = 1.01 m: 5 m RUN,
// 0.9 m SLOW (scale 0.82), 0.8 m a lower SLOW (0.65), 0.3 m STOP (below v_h T_r + C_tot).
TEST(SafetyDecision, EscalatesAtOnceAndReleasesOnlyAfterTheHoldTime) {
  Scene scene;
  MonoTimeNs t = 0;
  EXPECT_EQ(scene.run(t, 0, 5.0).command, SafetyCommand::kRun);
  const SafetyOutput& slow = scene.run(t += kCycleNs, 0, 0.9);
  EXPECT_EQ(slow.command, SafetyCommand::kSlow);
  const double first_scale = slow.speed_scale;
  const SafetyOutput& slower = scene.run(t += kCycleNs, 0, 0.8);
  EXPECT_EQ(slower.command, SafetyCommand::kSlow);
  EXPECT_LT(slower.speed_scale, first_scale);  // lower scale: at once
  EXPECT_EQ(scene.run(t += kCycleNs, 0, 0.3).command, SafetyCommand::kProtectiveStop);

  // Clear again: held for 0.5 s of stamps, then released.
  const MonoTimeNs clear_from = t + kCycleNs;
  for (t = clear_from; t < clear_from + 500'000'000; t += kCycleNs) {
    const SafetyOutput& out = scene.run(t, 0, 5.0);
    EXPECT_EQ(out.command, SafetyCommand::kProtectiveStop) << "at " << (t - clear_from);
    EXPECT_EQ(out.decided_command, SafetyCommand::kRun);
    EXPECT_TRUE(out.release_pending);
  }
  const SafetyOutput& released = scene.run(t, 0, 5.0);
  EXPECT_EQ(released.command, SafetyCommand::kRun);
  EXPECT_EQ(released.speed_scale, 1.0);
  EXPECT_FALSE(released.release_pending);
}

TEST(SafetyDecision, ReleaseGoesToTheMostRestrictiveCommandOfTheHold) {
  Scene scene;
  MonoTimeNs t = 0;
  EXPECT_EQ(scene.run(t, 0, 0.3).command, SafetyCommand::kProtectiveStop);
  const MonoTimeNs from = t + kCycleNs;
  for (t = from; t < from + 500'000'000; t += kCycleNs) {
    // One SLOW in the middle of clear cycles.
    const double d = (t == from + 5 * kCycleNs) ? 0.9 : 5.0;
    EXPECT_EQ(scene.run(t, 0, d).command, SafetyCommand::kProtectiveStop);
  }
  EXPECT_EQ(scene.run(t, 0, 5.0).command, SafetyCommand::kSlow);
  // A stamp that goes back restarts the hold: no release on it.
  EXPECT_EQ(scene.run(t - 2 * kCycleNs, 0, 5.0).command, SafetyCommand::kSlow);
}

TEST(SafetyDecision, EveryFailSafeCauseForcesTheSafeCommandAndIsNamed) {
  for (std::uint32_t bit = 1; bit <= (1U << 13); bit <<= 1) {
    Scene scene;
    const SafetyOutput& out = scene.run(0, bit);
    EXPECT_EQ(out.decided_command, SafetyCommand::kRun) << bit;
    EXPECT_EQ(out.command, SafetyCommand::kProtectiveStop) << bit;
    EXPECT_EQ(out.speed_scale, 0.0);
    EXPECT_TRUE(out.fail_safe_active);
    EXPECT_EQ(out.fail_safe_causes, bit);
    if (bit & kKnownFailSafeCauses) {
      EXPECT_NE(fail_safe_cause_name(bit), "unknown") << bit;
    } else {
      EXPECT_EQ(fail_safe_cause_name(bit), "unknown");
    }
  }
  EXPECT_EQ(fail_safe_cause_name(kCauseFusionOverrun), "fusion_overrun");
  Scene clear;
  EXPECT_EQ(clear.run(0).command, SafetyCommand::kRun);
  // Without a plan (required by default) the decision names missing_plan itself.
  const SafetyOutput& no_plan = clear.decision.decide({});
  EXPECT_EQ(no_plan.fail_safe_causes, kCauseMissingPlan);
  EXPECT_EQ(no_plan.command, SafetyCommand::kProtectiveStop);
}

TEST(SafetyDecision, ASlowSafeCommandNeverRelaxesAStop) {
  SafetyDecisionParams p = decision_params();
  p.fail_safe_command = SafetyCommand::kSlow;
  p.fail_safe_speed_scale = 0.2;
  {
    Scene scene(p);
    const SafetyOutput& out = scene.run(0, kCauseOdometryStale);
    EXPECT_EQ(out.command, SafetyCommand::kSlow);
    EXPECT_DOUBLE_EQ(out.speed_scale, 0.2);
  }
  {
    Scene scene(p);
    EXPECT_EQ(scene.run(0, kCauseOdometryStale, 0.3).command, SafetyCommand::kProtectiveStop);
  }
}

struct MalformedPlan {
  const char* name;
  std::vector<PlannedPose> poses;
  PlanStatus expected;
};

std::vector<MalformedPlan> malformed_plans() {
  std::vector<MalformedPlan> plans;
  plans.push_back({"empty", {}, PlanStatus::kEmpty});
  std::vector<PlannedPose> too_long;
  for (int i = 0; i < 600; ++i) too_long.push_back({0.01 * i, {0.003 * i, 0.0, 0.0}});
  plans.push_back({"too long", too_long, PlanStatus::kTooManyPoses});
  auto nan_pose = straight_plan();
  nan_pose[5].pose.x_m = std::numeric_limits<double>::quiet_NaN();
  plans.push_back({"NaN pose", nan_pose, PlanStatus::kNotFinite});
  auto inf_time = straight_plan();
  inf_time.back().t_s = std::numeric_limits<double>::infinity();
  plans.push_back({"inf time", inf_time, PlanStatus::kNotFinite});
  auto repeated = straight_plan();
  repeated[7].t_s = repeated[6].t_s;
  plans.push_back({"repeated time", repeated, PlanStatus::kTimesNotIncreasing});
  auto backwards = straight_plan();
  backwards[7].t_s = 0.1;
  plans.push_back({"time going back", backwards, PlanStatus::kTimesNotIncreasing});
  auto jump = straight_plan();
  jump[10].pose.y_m = 2.0;
  plans.push_back({"position jump", jump, PlanStatus::kJump});
  auto turn = straight_plan();
  turn[10].pose.yaw_rad = 1.5;
  plans.push_back({"heading jump", turn, PlanStatus::kJump});
  auto elsewhere = straight_plan();
  for (PlannedPose& p : elsewhere) p.pose.x_m += 2.0;
  plans.push_back({"starts away from the robot", elsewhere, PlanStatus::kStartsAwayFromRobot});
  auto old = straight_plan();
  for (PlannedPose& p : old) p.t_s -= 5.0;
  plans.push_back({"ended before now", old, PlanStatus::kEndsBeforeNow});
  return plans;
}

TEST(SafetyDecision, EachMalformedPlanIsRejectedWithItsReasonAndNotUsed) {
  for (const MalformedPlan& m : malformed_plans()) {
    Scene scene;
    scene.plan = m.poses;
    const SafetyOutput& out = scene.run(0);
    EXPECT_EQ(out.plan_status, m.expected) << m.name;
    EXPECT_TRUE(out.velocity_held) << m.name;
    EXPECT_TRUE(out.fail_safe_causes & kCauseMissingPlan) << m.name;
    EXPECT_EQ(out.command, SafetyCommand::kProtectiveStop) << m.name;
    // Swept with the current velocity held: 0.3 m after 1 s, straight.
    const Pose2D& at_1s = scene.decision.swept_poses()[10];
    EXPECT_NEAR(at_1s.x_m, 0.3, 1e-9) << m.name;
    EXPECT_NEAR(at_1s.y_m, 0.0, 1e-9) << m.name;
    EXPECT_NE(plan_status_name(out.plan_status), "unknown");
  }
}

TEST(SafetyDecision, ValidPlanIsUsedAndAbsentPlanHoldsTheVelocity) {
  Scene scene;
  // A plan that turns left: its poses are swept, not the straight velocity.
  scene.plan.clear();
  for (int i = 0; i <= 30; ++i) {
    const double t = 0.1 * i;
    scene.plan.push_back({t, {0.3 * t, 0.1 * t * t, 0.2 * t}});
  }
  const SafetyOutput& out = scene.run(0);
  EXPECT_EQ(out.plan_status, PlanStatus::kValid);
  EXPECT_FALSE(out.velocity_held);
  EXPECT_FALSE(out.fail_safe_active);
  EXPECT_NEAR(scene.decision.swept_poses()[10].y_m, 0.1, 1e-9);

  SafetyDecisionParams p = decision_params();
  p.plan_required = false;
  SafetyDecision lenient(p, prediction_params());
  SafetyInput in;
  in.velocity = {0.3, 0.0, 0.5};
  const SafetyOutput& held = lenient.decide(in);
  EXPECT_EQ(held.plan_status, PlanStatus::kAbsent);
  EXPECT_TRUE(held.velocity_held);
  EXPECT_FALSE(held.fail_safe_active);
  EXPECT_EQ(held.command, SafetyCommand::kRun);
  // A constant-twist arc: yaw 0.5 rad after 1 s.
  EXPECT_NEAR(lenient.swept_poses()[10].yaw_rad, 0.5, 1e-9);
  EXPECT_NEAR(lenient.swept_poses()[10].x_m, std::sin(0.5) / 0.5 * 0.3, 1e-9);
}

TEST(SafetyDecision, NoAllocationPerCycleAfterWarmUp) {
  Scene scene;
  const auto cycle = [&](int i) {
    const double t = 0.05 * i;
    scene.predictor.clear();
    for (int k = 0; k < 4; ++k) {
      const double x = 1.5 + k - kRobotSpeed * t;
      const std::array<GridCell, 2> cells{cell_at(x, 3.0 - 0.5 * t), cell_at(x + 0.1, 3.0)};
      scene.predictor.add(
          make_track(static_cast<std::uint64_t>(k + 1), x, 3.0 - 0.5 * t, 0.0, -0.5, k % 2 == 0),
          cells);
    }
    return scene.run(i * kCycleNs, i % 7 == 0 ? kCauseFusionOverrun : 0U, 0.2 * (i % 10)).command;
  };
  for (int i = 0; i < 5; ++i) cycle(i);
  std::size_t allocations = 0;
  {
    test::AllocationCounter counter;
    for (int i = 5; i < 60; ++i) cycle(i);
    allocations = counter.allocations();
  }
  EXPECT_EQ(allocations, 0U);
  {
    test::AllocationCounter counter;
    const std::vector<int> v(16);
    EXPECT_GE(counter.allocations(), 1U) << v.size();  // the counter does see allocations
  }
}

}  // namespace
}  // namespace safetrack

namespace safetrack {
namespace {

// A robot that has already slowed down: relative to its current speed the scale grows again
// (0.2 m/s allowed 0.06 m/s gives 0.3), which a controller scaling its 0.5 m/s command would
// turn into 0.15 m/s; relative to reference_speed_mps = 0.5 the scale keeps s * 0.5 = v_r,max.
TEST(SafetyDecision, ReferenceSpeedKeepsTheScaleRelativeToTheTopSpeed) {
  SafetyDecisionParams p = decision_params();
  p.min_speed_scale = 0.01;
  struct Result {
    SafetyCommand command;
    double scale;
    double separation;
  };
  const auto decide_at = [&](double x, double reference) {
    p.reference_speed_mps = reference;
    Scene scene(p);
    scene.person(x, 0.0, 0.0, 0.0, /*moving=*/false);
    SafetyInput in;
    in.tracks = scene.predictor.tracks();
    in.velocity = {0.2, 0.0, 0.0};  // already slowed down from 0.5 m/s
    const SafetyOutput& out = scene.decision.decide(in);
    return Result{out.decided_command, out.decided_speed_scale,
                  out.obstacles.empty() ? 0.0 : out.obstacles[0].equivalent_separation_m};
  };
  // The nearest obstacle position at which the slowed robot is told SLOW.
  double x = p.footprint.front_m + 0.2;
  while (x < 5.0 && decide_at(x, 0.0).command != SafetyCommand::kSlow) x += 0.01;
  const Result current = decide_at(x, 0.0);
  const Result top = decide_at(x, 0.5);
  ASSERT_EQ(current.command, SafetyCommand::kSlow) << x;
  ASSERT_EQ(top.command, SafetyCommand::kSlow) << x;
  EXPECT_DOUBLE_EQ(current.separation, top.separation);
  const double allowed = max_robot_speed_mps(p, top.separation, p.human_speed_floor_mps);
  ASSERT_LT(allowed, 0.2);
  EXPECT_NEAR(current.scale, allowed / 0.2, 1e-9);
  EXPECT_NEAR(top.scale, allowed / 0.5, 1e-9);
  EXPECT_LE(top.scale * 0.5, allowed + 1e-12);  // the commanded 0.5 m/s, scaled, stays within
  EXPECT_GT(current.scale * 0.5, allowed);      // what the current-speed scale would allow
}

}  // namespace
}  // namespace safetrack
