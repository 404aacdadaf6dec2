// The safety scenarios through the whole in-process pipeline (tools/safety-eval): lidars at their
// rates, odometry with noise, FusionCycle, Predictor, SafetyDecision, scored against the
// simulator's ground truth. Open loop (the robot does not obey the commands) unless a test says
// closed loop (SafetyRunParams::closed_loop: the simulated robot obeys, braking like the robot).
// Shortened scenario durations keep the whole file to a few seconds of pipeline time.
#include "safetrack/safety_eval/safety_eval.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>
#include <string>
#include <string_view>
#include <utility>

namespace safetrack::safety_eval {
namespace {

// These tests are about the pipeline (prediction against the stationary comparison, the closed
// loop), on the scenarios as designed: with C = 0.1 m. ISO 13855's C for the demo robot's floor
// lidars (1.12 m, the decision's default) stops the robot at the start of crossing and in the
// 1 m clutter aisle (docs/SAFETY.md); a test that sets C itself keeps its value.
constexpr double kScenarioIntrusionDistanceM = 0.1;

SafetyReport run(std::string_view scenario, double duration_s, bool assume_stationary,
                 SafetyRunParams p = {}) {
  if (p.decision.intrusion_distance_m == SafetyDecisionParams{}.intrusion_distance_m) {
    p.decision.intrusion_distance_m = kScenarioIntrusionDistanceM;
  }
  p.duration_s = duration_s;
  p.keep_trace = true;
  p.decision.assume_stationary = assume_stationary;
  auto r = run_safety_scenario(scenario, p);
  EXPECT_TRUE(r.has_value()) << scenario;
  return r.has_value() ? *r : SafetyReport{};
}

std::optional<double> earliest(const std::optional<double>& a, const std::optional<double>& b) {
  if (a && b) return std::min(*a, *b);
  return a ? a : b;
}

/// First SLOW or STOP set by a track on the person (in crossing the cabinet beside the start
/// slows the robot from the first cycle: that one does not count).
std::optional<double> first_person_reaction(const SafetyReport& r) {
  return earliest(r.first_person_slow_s, r.first_person_stop_s);
}

/// Brakes that start 0.3 s late: in crossing the person then comes closer than S_p (true
/// speeds), so the "before S_p" assertion has something to bite on.
SafetyDecisionParams late_brakes() {
  SafetyDecisionParams p;
  p.robot_reaction_time_s = 0.3;
  return p;
}

constexpr double kCrossingS = 8.0;  // the person has crossed ahead of the robot by 5 s

TEST(SafetyEval, FootprintSeparationOfCirclesAndBoxes) {
  const RobotFootprintParams fp;  // 0.4 front/rear, 0.3 left/right
  sim::Shape c;
  c.kind = sim::Shape::Kind::kCircle;
  c.cx_m = 1.4;
  c.radius_m = 0.1;
  EXPECT_NEAR(footprint_separation_m(fp, Pose2D{}, c), 0.9, 1e-12);
  // The robot turned by 90 degrees: its left side (0.3) faces +x... its front faces +y.
  EXPECT_NEAR(footprint_separation_m(fp, Pose2D{0.0, 0.0, 1.5707963267948966}, c), 1.0, 1e-12);
  sim::Shape b;
  b.kind = sim::Shape::Kind::kBox;
  b.cx_m = 0.0;
  b.cy_m = 1.5;
  b.half_x_m = 2.0;
  b.half_y_m = 0.2;
  EXPECT_NEAR(footprint_separation_m(fp, Pose2D{}, b), 1.0, 1e-12);  // edge to edge
  b.yaw_rad = 0.7853981633974483;  // turned: a corner comes closest
  b.half_x_m = 0.2;
  EXPECT_NEAR(footprint_separation_m(fp, Pose2D{}, b), 1.5 - 0.2 * std::sqrt(2.0) - 0.3, 1e-12);
  b.cy_m = 0.2;  // overlapping
  EXPECT_EQ(footprint_separation_m(fp, Pose2D{}, b), 0.0);
}

// crossing: the person walks across the robot's path ahead of it. Prediction sees the crossing
// coming; holding the person in place only reacts to how near they are now.
TEST(SafetyEval, CrossingPredictionSlowsNoLaterThanAssumingStationary) {
  const SafetyReport predicted = run("crossing", kCrossingS, false);
  const SafetyReport held = run("crossing", kCrossingS, true);
  ASSERT_TRUE(predicted.has_person);
  ASSERT_TRUE(predicted.first_slow_s.has_value());
  if (held.first_slow_s) {
    EXPECT_LE(*predicted.first_slow_s, *held.first_slow_s);
  }
  // The same for the first slow-down the person causes.
  ASSERT_TRUE(predicted.first_person_slow_s.has_value());
  if (held.first_person_slow_s) {
    EXPECT_LE(*predicted.first_person_slow_s, *held.first_person_slow_s);
  }
}

// crossing: the person makes the robot slow or stop before the true separation falls below S_p
// (true speeds), and the robot never runs at full speed while it is below. With the default
// robot the separation stays just above S_p (1.23 m against 1.18 m, open loop); with brakes
// 0.3 s late it falls below, and the decision (knowing the late brakes) still reacts first.
TEST(SafetyEval, CrossingSlowsBeforeTheSeparationFallsBelowSp) {
  for (const bool late : {false, true}) {
    for (const bool stationary : {false, true}) {
      SCOPED_TRACE(std::string(stationary ? "assume_stationary" : "prediction") +
                   (late ? ", late brakes" : ""));
      SafetyRunParams p;
      if (late) p.decision = late_brakes();
      const SafetyReport r = run("crossing", kCrossingS, stationary, p);
      const std::optional<double> reacted = first_person_reaction(r);
      ASSERT_TRUE(reacted.has_value());
      if (late) {
        ASSERT_TRUE(r.first_sp_violation_s.has_value());  // not vacuous
      }
      if (r.first_sp_violation_s) {
        EXPECT_LT(*reacted, *r.first_sp_violation_s);
      }
      EXPECT_EQ(r.sp_violation_run_cycles, 0U);
      EXPECT_GE(r.min_run_margin_m, 0.0);
    }
  }
}

// The scoring does catch a decision that lets the person come too close: the decision told of
// neither the human speed floor nor any latency or intrusion distance, scored against the robot
// with late brakes, runs while the separation is below S_p.
TEST(SafetyEval, ScoringCatchesADecisionThatUnderestimatesSp) {
  SafetyRunParams p;
  p.decision.human_speed_floor_mps = 0.0;
  p.decision.reaction_time_s = 0.0;
  p.decision.robot_reaction_time_s = 0.0;
  p.decision.braking_decel_mps2 = 50.0;
  p.decision.intrusion_distance_m = 0.0;
  p.decision.sensing_uncertainty_m = 0.0;
  p.decision.robot_uncertainty_m = 0.0;
  p.reference = late_brakes();
  const SafetyReport r = run("crossing", kCrossingS, true, p);
  EXPECT_GT(r.sp_violation_run_cycles, 0U);
  EXPECT_LT(r.min_run_margin_m, 0.0);
}

// Nobody comes near: no protective stop, with prediction or without.
TEST(SafetyEval, NoStopWhenNobodyComesNear) {
  for (const bool stationary : {false, true}) {
    SCOPED_TRACE(stationary ? "assume_stationary" : "prediction");
    const SafetyReport past = run("walk_past", 12.0, stationary);
    ASSERT_TRUE(past.has_person);
    EXPECT_GT(past.min_person_separation_m, 1.5);  // the person did pass, 2 m clear
    EXPECT_EQ(past.stop_cycles, 0U);
    EXPECT_FALSE(past.first_stop_s.has_value());
    const SafetyReport still = run("static_only", 5.0, stationary);
    EXPECT_EQ(still.stop_cycles, 0U);
    EXPECT_GT(still.run_cycles, 0U);
  }
}

// The clutter aisle (0.2 m/s, furniture 1 m clear each side, nothing moves): no protective stop.
// Coasting tracks of furniture grew their enlargement by their velocity uncertainty and stopped
// the robot from 18.2 s; they are held in place now (tracker.hpp, coasting).
TEST(SafetyEval, NoStopInTheClutterAisle) {
  const SafetyReport r = run("clutter", 25.0, false);
  EXPECT_FALSE(r.has_person);
  EXPECT_EQ(r.stop_cycles, 0U);
  EXPECT_FALSE(r.first_stop_s.has_value());
  EXPECT_GT(r.min_object_separation_m, 0.9);
}

SafetyRunParams closed_loop() {
  SafetyRunParams p;
  p.closed_loop = true;
  return p;
}

// Closed loop, crossing: the obeying robot comes to a standstill before the person and never
// touches them; it keeps more separation than the scripted robot of the open-loop run, which
// drives on to 0.16 m.
TEST(SafetyEval, ClosedLoopCrossingStopsBeforeThePerson) {
  for (const bool stationary : {false, true}) {
    SCOPED_TRACE(stationary ? "assume_stationary" : "prediction");
    const SafetyReport open = run("crossing", kCrossingS, stationary);
    const SafetyReport closed = run("crossing", kCrossingS, stationary, closed_loop());
    EXPECT_FALSE(open.closed_loop);
    ASSERT_TRUE(closed.closed_loop);
    ASSERT_TRUE(closed.has_person);
    // With the upper confidence bound of the person's speed (above the floor while the walk's
    // velocity converges) the predicted run slows the robot early enough that it need not stop.
    ASSERT_TRUE(closed.first_person_stop_s.has_value() || !stationary);
    ASSERT_TRUE(first_person_reaction(closed).has_value());
    if (closed.first_person_stop_s) {
      // The robot did stand still (actual scale 0) before the person came closest to it: it
      // waited for the person instead of driving on. (The closed loop's own closest approach:
      // having slowed first, the robot is behind where the open-loop robot is at the open
      // loop's closest approach, and stands still later than that time.)
      const auto standing =
          std::find_if(closed.trace.begin(), closed.trace.end(),
                       [](const CycleRecord& c) { return c.true_speed_scale == 0.0; });
      ASSERT_NE(standing, closed.trace.end());
      if (stationary) {
        EXPECT_LE(standing->t_s, closed.min_person_separation_t_s);
      } else {
        // With prediction the robot slows early and may still be creeping when the person
        // comes closest (and stand still later): it must not be at full speed then.
        const auto closest = std::find_if(
            closed.trace.begin(), closed.trace.end(),
            [&](const CycleRecord& c) { return c.t_s >= closed.min_person_separation_t_s; });
        ASSERT_NE(closest, closed.trace.end());
        EXPECT_LT(closest->true_speed_scale, 1.0);
      }
      std::printf(
          "crossing closed loop (%s): standing at %.2f s, closest %.3f m at %.2f s "
          "(open loop: %.3f m at %.2f s)\n",
          stationary ? "stationary" : "prediction", standing->t_s, closed.min_person_separation_m,
          closed.min_person_separation_t_s, open.min_person_separation_m,
          open.min_person_separation_t_s);
    }
    EXPECT_FALSE(closed.contact);
    EXPECT_GT(closed.min_person_separation_m, 0.0);
    EXPECT_GT(closed.min_person_separation_m, open.min_person_separation_m);
    EXPECT_EQ(closed.sp_violation_run_cycles, 0U);
    // It lost ground to the stop: less path than the scripted 0.5 m/s * 8 s.
    EXPECT_LT(closed.robot_path_m, open.robot_path_m);
    EXPECT_NEAR(open.robot_path_m, 0.5 * kCrossingS, 1e-9);
  }
}

// Closed loop, nobody near: no SLOW or STOP, so the robot is never held up and ends exactly
// where the open-loop (scripted) robot does.
TEST(SafetyEval, ClosedLoopNobodyNearNeverHoldsTheRobotUp) {
  for (const bool stationary : {false, true}) {
    SCOPED_TRACE(stationary ? "assume_stationary" : "prediction");
    for (const auto& [scenario, duration] :
         {std::pair<std::string_view, double>{"walk_past", 12.0}, {"static_only", 5.0}}) {
      SCOPED_TRACE(std::string(scenario));
      const SafetyReport open = run(scenario, duration, stationary);
      const SafetyReport closed = run(scenario, duration, stationary, closed_loop());
      EXPECT_EQ(closed.stop_cycles, 0U);
      EXPECT_EQ(closed.slow_cycles, 0U);
      EXPECT_NEAR(closed.robot_progress_s, open.robot_progress_s, 1e-9);
      EXPECT_NEAR(closed.robot_progress_s, closed.duration_s, 1e-9);
      EXPECT_NEAR(closed.robot_path_m, open.robot_path_m, 1e-9);
      EXPECT_FALSE(closed.contact);
    }
  }
}

// Closed loop with the human speed floor below the walking speed (a sensitivity study, not ISO):
// prediction reacts to the crossing person no later than holding them in place, keeps at least
// as much separation, and never runs below S_p.
TEST(SafetyEval, ClosedLoopPredictionKeepsAtLeastTheStationarySeparation) {
  SafetyRunParams p = closed_loop();
  p.decision.human_speed_floor_mps = 0.5;
  const SafetyReport predicted = run("crossing", kCrossingS, false, p);
  const SafetyReport held = run("crossing", kCrossingS, true, p);
  const std::optional<double> reacted = first_person_reaction(predicted);
  ASSERT_TRUE(reacted.has_value());
  if (const std::optional<double> held_reacted = first_person_reaction(held)) {
    EXPECT_LE(*reacted, *held_reacted);
  }
  EXPECT_GE(predicted.min_person_separation_m, held.min_person_separation_m);
  EXPECT_EQ(predicted.sp_violation_run_cycles, 0U);
  EXPECT_FALSE(predicted.contact);
}

}  // namespace
}  // namespace safetrack::safety_eval
