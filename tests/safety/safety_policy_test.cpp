// The safety policy: one test per fail-safe cause it raises and per combination that matters,
// the stamp admission, and the hot-path rule.
#include "safetrack/core/safety_policy.hpp"

#include <gtest/gtest.h>

#include <array>
#include <limits>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
#include "safetrack/core/safety_decision.hpp"

namespace safetrack {
namespace {

constexpr MonoTimeNs kMs = 1'000'000;
constexpr MonoTimeNs kNow = 1'000'000 * kMs;  // 1000 s after boot
constexpr MonoTimeNs kDeadline = 200 * kMs;

PolicySensor fresh_sensor(MonoTimeNs age_ns = 10 * kMs, bool required = true) {
  return {required, true, kNow - age_ns, kDeadline, SensorCondition::kOk};
}

PolicyInput fresh_input(MonoTimeNs age_ns = 10 * kMs) {
  return {true, true, kNow - age_ns, kDeadline, false};
}

/// Two fresh required sensors, odometry enabled and fresh, fusion on time: no cause.
struct PolicyTest : ::testing::Test {
  PolicyTest() {
    sensors = {fresh_sensor(), fresh_sensor(20 * kMs)};
    in.now_ns = kNow;
    in.reaction_time_s = 0.1;
    in.odometry = fresh_input();
    in.period_ns = 50 * kMs;
    in.previous_cycle_ns = 5 * kMs;
  }
  SafetyPolicyOutput evaluate() {
    in.sensors = sensors;
    return evaluate_safety_policy(params, in, states);
  }
  SafetyPolicyParams params;
  std::vector<PolicySensor> sensors;
  SafetyPolicyInput in;
  std::array<SensorVerdict, 4> states{};
};

TEST_F(PolicyTest, EverythingFreshRaisesNoCause) {
  const SafetyPolicyOutput out = evaluate();
  EXPECT_EQ(out.causes, 0U);
  EXPECT_TRUE(out.required_sensors_ok);
  EXPECT_EQ(states[0], SensorVerdict::kOk);
  EXPECT_EQ(states[1], SensorVerdict::kOk);
  EXPECT_EQ(out.odometry, InputVerdict::kOk);
  EXPECT_EQ(out.joint_states, InputVerdict::kDisabled);
  // The oldest data behind the decision: the second sensor's batch, 20 ms old.
  EXPECT_EQ(out.data_stamp_ns, kNow - 20 * kMs);
  EXPECT_EQ(out.data_age_ns, 20 * kMs);
  EXPECT_EQ(out.oldest_sensor, 1U);
}

// Item 1: no grace period after the start. A sensor never seen is waiting, whatever the time
// since the start, and a required one holds the output in startup.
TEST_F(PolicyTest, RequiredSensorNeverSeenIsStartupFromTheFirstCycle) {
  sensors[1] = {true, false, 0, kDeadline, SensorCondition::kOk};
  const SafetyPolicyOutput out = evaluate();
  EXPECT_EQ(out.causes, kCauseStartup);
  EXPECT_EQ(states[1], SensorVerdict::kWaiting);
  EXPECT_FALSE(out.required_sensors_ok);
  // The data stamp names only data the decision has.
  EXPECT_EQ(out.data_stamp_ns, kNow - 10 * kMs);
}

// At start-up the CAN safety frame carries the fail-safe command (issue 11 item 1: the receiver
// sees STOP from its first frame); once a required sensor is lost it goes silent, so the
// receiver's timeout stops the robot.
TEST_F(PolicyTest, CyclicOutputCarriesTheStartupStopButNotALostSensor) {
  EXPECT_TRUE(evaluate().cyclic_output_allowed);
  sensors[1] = {true, false, 0, kDeadline, SensorCondition::kOk};  // waiting
  EXPECT_TRUE(evaluate().cyclic_output_allowed);
  sensors[1] = fresh_sensor(kDeadline + kMs);  // stale
  EXPECT_FALSE(evaluate().cyclic_output_allowed);
  sensors[1] = fresh_sensor();
  sensors[1].condition = SensorCondition::kBlind;
  EXPECT_FALSE(evaluate().cyclic_output_allowed);
  sensors[1] = fresh_sensor(kDeadline + kMs, false);  // an optional sensor lost: still sent
  EXPECT_TRUE(evaluate().cyclic_output_allowed);
}

// From the review of issue 11: with no sensor marked required, all of them waiting or lost gave
// no cause and an empty grid, RUN with nothing seen. One optional sensor ok is enough.
TEST_F(PolicyTest, NoSensorOkFailsSafeEvenWhenNoneIsRequired) {
  sensors = {{false, false, 0, kDeadline, SensorCondition::kOk},
             {false, false, 0, kDeadline, SensorCondition::kOk}};
  SafetyPolicyOutput out = evaluate();
  EXPECT_EQ(out.causes, kCauseStartup);
  EXPECT_TRUE(out.cyclic_output_allowed);
  sensors[0] = fresh_sensor(kDeadline + kMs, false);  // seen, then lost; the other never seen
  out = evaluate();
  EXPECT_EQ(out.causes, kCauseStartup | kCauseRequiredSensorStale);
  EXPECT_FALSE(out.cyclic_output_allowed);
  sensors[1] = fresh_sensor(10 * kMs, false);  // one ok: degraded, no cause
  out = evaluate();
  EXPECT_EQ(out.causes, 0U);
  EXPECT_TRUE(out.optional_sensor_down);
}

TEST_F(PolicyTest, NoSensorSeenYetIsStartupWithoutDataStamp) {
  for (PolicySensor& s : sensors) s = {true, false, 0, kDeadline, SensorCondition::kOk};
  in.odometry = {true, false, 0, kDeadline, false};
  const SafetyPolicyOutput out = evaluate();
  EXPECT_EQ(out.causes, kCauseStartup);
  EXPECT_EQ(out.data_stamp_ns, 0);
  EXPECT_EQ(out.odometry, InputVerdict::kWaiting);
}

TEST_F(PolicyTest, EnabledInputNeverSeenIsStartup) {
  in.joint_states = {true, false, 0, kDeadline, false};
  EXPECT_EQ(evaluate().causes, kCauseStartup);
  in.joint_states = fresh_input();
  in.plan = {true, false, 0, kDeadline, false};
  const SafetyPolicyOutput out = evaluate();
  EXPECT_EQ(out.causes, kCauseStartup);
  EXPECT_EQ(out.plan, InputVerdict::kWaiting);
}

TEST_F(PolicyTest, OptionalSensorNeverSeenOnlyDegrades) {
  sensors.push_back({false, false, 0, kDeadline, SensorCondition::kOk});
  const SafetyPolicyOutput out = evaluate();
  EXPECT_EQ(out.causes, 0U);
  EXPECT_EQ(states[2], SensorVerdict::kWaiting);
  EXPECT_TRUE(out.optional_sensor_down);
  EXPECT_TRUE(out.required_sensors_ok);
}

TEST_F(PolicyTest, RequiredSensorPastItsDeadlineIsStale) {
  sensors[0] = fresh_sensor(kDeadline + 1);
  in.reaction_time_s = 10.0;  // only staleness here
  const SafetyPolicyOutput out = evaluate();
  EXPECT_EQ(out.causes, kCauseRequiredSensorStale);
  EXPECT_EQ(states[0], SensorVerdict::kStale);
  // At the deadline exactly it is still fresh.
  sensors[0] = fresh_sensor(kDeadline);
  EXPECT_EQ(evaluate().causes, 0U);
}

TEST_F(PolicyTest, BlindAndFaultedRequiredSensorsWinOverFreshBatches) {
  sensors[0].condition = SensorCondition::kBlind;
  EXPECT_EQ(evaluate().causes, kCauseRequiredSensorBlind);
  EXPECT_EQ(states[0], SensorVerdict::kBlind);
  sensors[0].condition = SensorCondition::kFaulted;
  EXPECT_EQ(evaluate().causes, kCauseRequiredSensorFaulted);
  EXPECT_EQ(states[0], SensorVerdict::kFaulted);
  // Also before the first batch: the driver knows why nothing comes.
  sensors[0] = {true, false, 0, kDeadline, SensorCondition::kFaulted};
  EXPECT_EQ(evaluate().causes, kCauseRequiredSensorFaulted);
}

TEST_F(PolicyTest, BlindOptionalSensorOnlyDegrades) {
  sensors.push_back(fresh_sensor(10 * kMs, false));
  sensors[2].condition = SensorCondition::kBlind;
  const SafetyPolicyOutput out = evaluate();
  EXPECT_EQ(out.causes, 0U);
  EXPECT_TRUE(out.optional_sensor_down);
  EXPECT_EQ(states[2], SensorVerdict::kBlind);
}

TEST_F(PolicyTest, StaleOdometryAndJointStates) {
  in.odometry = fresh_input(kDeadline + 1);
  EXPECT_EQ(evaluate().causes, kCauseOdometryStale);
  in.odometry = fresh_input();
  in.joint_states = fresh_input(kDeadline + 1);
  const SafetyPolicyOutput out = evaluate();
  EXPECT_EQ(out.causes, kCauseJointStateStale);
  EXPECT_EQ(out.joint_states, InputVerdict::kStale);
}

// A stale plan is the decision's to judge (absent plan -> missing_plan with plan_required).
TEST_F(PolicyTest, StalePlanIsLeftToTheDecision) {
  in.plan = fresh_input(kDeadline + 1);
  const SafetyPolicyOutput out = evaluate();
  EXPECT_EQ(out.causes, 0U);
  EXPECT_EQ(out.plan, InputVerdict::kStale);
}

TEST_F(PolicyTest, SeveralWritersOfAnInputAreAConflict) {
  in.odometry.conflict = true;
  const SafetyPolicyOutput out = evaluate();
  EXPECT_EQ(out.causes, kCauseInputConflict);
  EXPECT_EQ(out.odometry, InputVerdict::kConflict);
  in.odometry.conflict = false;
  in.plan = fresh_input();
  in.plan.conflict = true;
  EXPECT_EQ(evaluate().causes, kCauseInputConflict);
}

// Item 10: the oldest required picture older than reaction_time_s.
TEST_F(PolicyTest, DataOlderThanTheReactionTimeIsLatencyExceeded) {
  sensors[1] = fresh_sensor(101 * kMs);
  SafetyPolicyOutput out = evaluate();
  EXPECT_EQ(out.causes, kCauseLatencyExceeded);
  EXPECT_EQ(out.data_age_ns, 101 * kMs);
  EXPECT_EQ(out.oldest_sensor, 1U);
  sensors[1] = fresh_sensor(100 * kMs);
  EXPECT_EQ(evaluate().causes, 0U);
  // Optional sensors do not count.
  sensors.push_back(fresh_sensor(150 * kMs, false));
  out = evaluate();
  EXPECT_EQ(out.causes, 0U);
  EXPECT_EQ(out.data_age_ns, 100 * kMs);
}

// Between two scans a sensor's newest batch ages by up to one scan period while the next is on
// its way (the decision's detection_time_s covers that wait): only what is older than the period
// plus the reaction time means the pipeline was late, judged per sensor against its own period.
TEST_F(PolicyTest, LatencyIsJudgedBeyondEachSensorsScanPeriod) {
  sensors[0] = fresh_sensor(160 * kMs);
  sensors[0].scan_period_ns = 67 * kMs;  // a 15 Hz lidar just before its next scan
  sensors[1] = fresh_sensor(30 * kMs);
  sensors[1].scan_period_ns = 25 * kMs;  // a 40 Hz lidar
  SafetyPolicyOutput out = evaluate();
  EXPECT_EQ(out.causes, 0U);
  EXPECT_EQ(out.data_age_ns, 160 * kMs);  // still reported as the age of the oldest picture
  EXPECT_EQ(out.oldest_sensor, 0U);
  // The 40 Hz lidar is late at 126 ms although the 15 Hz one is older.
  sensors[1] = fresh_sensor(126 * kMs);
  sensors[1].scan_period_ns = 25 * kMs;
  out = evaluate();
  EXPECT_EQ(out.causes, kCauseLatencyExceeded);
  EXPECT_EQ(out.late_sensor, 1U);
  EXPECT_EQ(out.late_age_ns, 126 * kMs);
  EXPECT_EQ(out.oldest_sensor, 0U);
  sensors[1].newest_stamp_ns = kNow - 30 * kMs;
  sensors[0].newest_stamp_ns = kNow - 168 * kMs;  // 101 ms beyond its period
  out = evaluate();
  EXPECT_EQ(out.causes, kCauseLatencyExceeded);
  EXPECT_EQ(out.late_sensor, 0U);
}

TEST_F(PolicyTest, NonFiniteReactionTimeFailsClosed) {
  in.reaction_time_s = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(evaluate().causes, kCauseLatencyExceeded);
}

// A stale sensor is old data too: both are named.
TEST_F(PolicyTest, StaleRequiredSensorIsAlsoLatencyExceeded) {
  sensors[0] = fresh_sensor(kDeadline + 1);
  EXPECT_EQ(evaluate().causes, kCauseRequiredSensorStale | kCauseLatencyExceeded);
}

// Item 10: a cycle that took longer than its period is an overrun, even without a missed
// deadline; so are whole missed periods.
TEST_F(PolicyTest, LateCycleAndMissedPeriodsAreOverruns) {
  in.previous_cycle_ns = 50 * kMs + 1;
  SafetyPolicyOutput out = evaluate();
  EXPECT_EQ(out.causes, kCauseFusionOverrun);
  EXPECT_TRUE(out.overrun_late);
  EXPECT_FALSE(out.overrun_missed);
  in.previous_cycle_ns = 50 * kMs;
  EXPECT_EQ(evaluate().causes, 0U);
  in.missed_periods = 1;
  out = evaluate();
  EXPECT_EQ(out.causes, kCauseFusionOverrun);
  EXPECT_TRUE(out.overrun_missed);
}

// Item 3: every kind of overflow, in the cycle it happens, and only then.
TEST_F(PolicyTest, EveryOverflowIsCapacityOverflow) {
  const std::array<std::pair<std::uint64_t PolicyOverflows::*, std::uint8_t>, 4> kinds{{
      {&PolicyOverflows::clusters, kOverflowClusters},
      {&PolicyOverflows::tracks, kOverflowTracks},
      {&PolicyOverflows::hypotheses, kOverflowHypotheses},
      {&PolicyOverflows::candidates, kOverflowCandidates},
  }};
  for (const auto& [field, bit] : kinds) {
    in.overflows = {};
    in.overflows.*field = 1;
    const SafetyPolicyOutput out = evaluate();
    EXPECT_EQ(out.causes, kCauseCapacityOverflow) << static_cast<int>(bit);
    EXPECT_EQ(out.overflows, bit);
  }
  in.overflows = {};
  EXPECT_EQ(evaluate().causes, 0U);
}

TEST_F(PolicyTest, NonFiniteValueIsNonFinite) {
  in.non_finite = true;
  EXPECT_EQ(evaluate().causes, kCauseNonFinite);
}

// Items 11 and 13: stamps ahead of now.
TEST(AdmitStamp, RefusesBeyondTheLeadAndClampsWithinIt) {
  const MonoTimeNs lead = 5 * kMs;
  EXPECT_EQ(admit_stamp(kNow - kMs, kNow, lead), kNow - kMs);
  EXPECT_EQ(admit_stamp(kNow + lead, kNow, lead), kNow);  // never fresher than now
  EXPECT_FALSE(admit_stamp(kNow + lead + 1, kNow, lead).has_value());
  EXPECT_FALSE(admit_stamp(std::numeric_limits<MonoTimeNs>::max(), kNow, lead).has_value());
  EXPECT_EQ(admit_stamp(std::numeric_limits<MonoTimeNs>::min(), kNow, lead),
            std::numeric_limits<MonoTimeNs>::min());
  SafetyPolicyParams p;
  EXPECT_EQ(max_stamp_lead_ns(p), 5 * kMs);
}

// A stamp ahead that reaches the policy all the same never counts as fresh data.
TEST_F(PolicyTest, SensorStampAheadIsStaleNeverFresh) {
  sensors[0].newest_stamp_ns = kNow + 1'000'000'000 * kMs;  // 10^6 s ahead
  SafetyPolicyOutput out = evaluate();
  EXPECT_EQ(out.causes, kCauseRequiredSensorStale);
  EXPECT_EQ(states[0], SensorVerdict::kStampAhead);
  // It is not the data behind the decision either.
  EXPECT_EQ(out.data_stamp_ns, kNow - 20 * kMs);
  // Within the lead it is fresh, aged 0.
  sensors[0].newest_stamp_ns = kNow + 5 * kMs;
  sensors[1] = fresh_sensor(0);
  out = evaluate();
  EXPECT_EQ(out.causes, 0U);
  EXPECT_EQ(out.data_age_ns, 0);
}

// Item 11: an input stamped ahead is not fresh for its lead plus its deadline.
TEST_F(PolicyTest, InputStampAheadIsStaleNeverFresh) {
  in.odometry.stamp_ns = kNow + 1'000 * kMs;
  const SafetyPolicyOutput out = evaluate();
  EXPECT_EQ(out.causes, kCauseOdometryStale);
  EXPECT_EQ(out.odometry, InputVerdict::kStampAhead);
}

// Item 13 as it happened: stamps 10^6 s ahead arrive for a second, then the sensor goes silent.
// Refused at admission, they never become the newest stamp; the policy never sees the sensor
// fresh, from the first cycle to long after the silence.
TEST_F(PolicyTest, FutureStampsThenSilenceNeverLookFresh) {
  const MonoTimeNs lead = max_stamp_lead_ns(params);
  sensors[1] = {true, false, 0, kDeadline, SensorCondition::kOk};
  for (MonoTimeNs t = kNow; t < kNow + 3000 * kMs; t += 50 * kMs) {
    // For the first second, each cycle a batch stamped 10^6 s ahead; then nothing.
    if (t < kNow + 1000 * kMs) {
      if (const auto kept = admit_stamp(t + 1'000'000'000 * kMs, t, lead)) {
        sensors[1].seen = true;
        sensors[1].newest_stamp_ns = std::max(sensors[1].newest_stamp_ns, *kept);
      }
    }
    sensors[0] = {true, true, t - 10 * kMs, kDeadline, SensorCondition::kOk};
    in.now_ns = t;
    in.odometry.stamp_ns = t - 10 * kMs;
    const SafetyPolicyOutput out = evaluate();
    EXPECT_NE(out.causes, 0U) << "at " << (t - kNow) / kMs << " ms";
    EXPECT_NE(states[1], SensorVerdict::kOk);
  }
}

// The combination after a restart while driving: nothing seen yet, the first cycle late.
TEST_F(PolicyTest, CausesAccumulate) {
  sensors[0] = {true, false, 0, kDeadline, SensorCondition::kOk};
  sensors[1] = fresh_sensor(150 * kMs);
  in.odometry = fresh_input(kDeadline + 1);
  in.missed_periods = 2;
  in.overflows.tracks = 3;
  const SafetyPolicyOutput out = evaluate();
  EXPECT_EQ(out.causes, kCauseStartup | kCauseLatencyExceeded | kCauseOdometryStale |
                            kCauseFusionOverrun | kCauseCapacityOverflow);
}

TEST_F(PolicyTest, NoSensorsAtAllIsNeverHealthy) {
  sensors.clear();
  EXPECT_FALSE(evaluate().required_sensors_ok);
}

TEST_F(PolicyTest, EvaluatingDoesNotAllocate) {
  in.sensors = sensors;
  test::AllocationCounter counter;
  for (int i = 0; i < 100; ++i) (void)evaluate_safety_policy(params, in, states);
  EXPECT_EQ(counter.allocations(), 0U);
}

// ---- Run-time calibration check

CalibrationCheckParams check_params() {
  CalibrationCheckParams p;
  p.max_misfit_fraction = 0.05;
  p.min_judged_pixels = 1000;
  p.max_misfit_pixels = 20000;
  p.raise_after_s = 1.0;
  p.clear_after_s = 3.0;
  p.clear_ratio = 0.5;
  return p;
}

TEST(CalibrationCheck, JudgesEachFrameByFractionAndCount) {
  const CalibrationCheck c(check_params());
  EXPECT_EQ(c.judge(10000, 100), CalibrationFrame::kClean);       // 1 %
  EXPECT_EQ(c.judge(10000, 400), CalibrationFrame::kBetween);     // 4 %: above half the bound
  EXPECT_EQ(c.judge(10000, 600), CalibrationFrame::kOver);        // 6 %
  EXPECT_EQ(c.judge(900, 99), CalibrationFrame::kNotJudged);      // 900 in view: too few
  EXPECT_EQ(c.judge(0, 0), CalibrationFrame::kNotJudged);         // the robot out of view
  EXPECT_EQ(c.judge(500000, 20001), CalibrationFrame::kOver);     // the count bound, at 4 %
  EXPECT_EQ(c.judge(400000, 12000), CalibrationFrame::kBetween);  // 3 %, but > half the count
  // Exactly at the bounds is not over.
  EXPECT_EQ(c.judge(10000, 500), CalibrationFrame::kBetween);
  EXPECT_EQ(c.judge(1000000, 20000), CalibrationFrame::kBetween);
}

TEST(CalibrationCheck, RaisesAfterSustainedOverFramesOnly) {
  CalibrationCheck c(check_params());
  // 10 Hz frames, over from t = 0: invalid at the frame 1.0 s after the first over frame.
  for (int k = 0; k < 10; ++k) {
    EXPECT_EQ(c.update(k * 100 * kMs, 10000, 1000), CalibrationFrame::kOver);
    EXPECT_FALSE(c.invalid()) << "frame " << k;
  }
  c.update(1000 * kMs, 10000, 1000);
  EXPECT_TRUE(c.invalid());
  EXPECT_NEAR(c.last_fraction(), 0.1, 1e-12);

  // A frame in between restarts the run: over frames 0.9 s, one good frame, 0.9 s again.
  CalibrationCheck d(check_params());
  MonoTimeNs t = 0;
  for (int round = 0; round < 5; ++round) {
    for (int k = 0; k < 10; ++k, t += 100 * kMs) d.update(t, 10000, 1000);
    d.update(t, 10000, 400);  // between: not over
    t += 100 * kMs;
    EXPECT_FALSE(d.invalid()) << "round " << round;
  }
  // Frames without the robot in view neither count nor break the run.
  CalibrationCheck e(check_params());
  e.update(0, 10000, 1000);
  e.update(500 * kMs, 0, 0);
  EXPECT_FALSE(e.invalid());
  e.update(1000 * kMs, 10000, 1000);
  EXPECT_TRUE(e.invalid());
}

TEST(CalibrationCheck, ClearsWithHysteresisAfterSustainedCleanFrames) {
  CalibrationCheck c(check_params());
  c.update(0, 10000, 1000);
  c.update(1000 * kMs, 10000, 1000);
  ASSERT_TRUE(c.invalid());
  // Below the bound but above half of it (between): stays invalid however long.
  for (int k = 1; k <= 100; ++k) c.update(1000 * kMs + k * 100 * kMs, 10000, 400);
  EXPECT_TRUE(c.invalid());
  // The robot out of view: no evidence, stays invalid (fail closed).
  for (int k = 1; k <= 100; ++k) c.update(11000 * kMs + k * 100 * kMs, 0, 0);
  EXPECT_TRUE(c.invalid());
  // Clean frames: cleared 3 s after the first clean one, not before.
  const MonoTimeNs t0 = 30000 * kMs;
  for (int k = 0; k < 30; ++k) {
    c.update(t0 + k * 100 * kMs, 10000, 100);
    EXPECT_TRUE(c.invalid()) << "clean frame " << k;
  }
  c.update(t0 + 3000 * kMs, 10000, 100);
  EXPECT_FALSE(c.invalid());
}

TEST(CalibrationCheck, DisabledNeverRaises) {
  CalibrationCheckParams p = check_params();
  p.enabled = false;
  CalibrationCheck c(p);
  for (int k = 0; k < 100; ++k) c.update(k * 100 * kMs, 1000, 100000);
  EXPECT_FALSE(c.invalid());
}

TEST_F(PolicyTest, InvalidCalibrationOfAnyCameraIsItsCause) {
  EXPECT_EQ(evaluate().causes & kCauseInvalidCalibration, 0U);
  sensors[1].calibration_invalid = true;
  SafetyPolicyOutput out = evaluate();
  EXPECT_EQ(out.causes, static_cast<std::uint32_t>(kCauseInvalidCalibration));
  EXPECT_EQ(out.calibration_sensor, 1U);
  EXPECT_TRUE(out.required_sensors_ok);  // the sensor itself delivers: not stale or blind
  EXPECT_EQ(states[1], SensorVerdict::kOk);
  // An optional camera too: its points are placed wrongly, not merely missing.
  sensors[1].required = false;
  out = evaluate();
  EXPECT_EQ(out.causes, static_cast<std::uint32_t>(kCauseInvalidCalibration));
  EXPECT_EQ(std::string(fail_safe_cause_name(kCauseInvalidCalibration)), "invalid_calibration");
}

TEST(PolicyNames, EveryVerdictHasAName) {
  for (int v = 0; v <= static_cast<int>(SensorVerdict::kStampAhead); ++v) {
    EXPECT_NE(sensor_verdict_name(static_cast<SensorVerdict>(v)), "unknown") << v;
  }
  for (int v = 0; v <= static_cast<int>(InputVerdict::kConflict); ++v) {
    EXPECT_NE(input_verdict_name(static_cast<InputVerdict>(v)), "unknown") << v;
  }
}

}  // namespace
}  // namespace safetrack
