// The scan plausibility monitor (drivers/common/plausibility.hpp): a lidar that sends fresh but
// empty or near-field-only scans is blind after blind_after_scans of them in a row, and trusted
// again only after recover_after_scans good ones. Pure: counts in, cause out.
#include "safetrack/drivers/plausibility.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

namespace safetrack::drivers {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

PlausibilityParams params() {
  PlausibilityParams p;
  p.min_valid_fraction = 0.1;
  p.near_field_m = 0.1;
  p.max_near_field_fraction = 0.5;
  p.blind_after_scans = 3;
  p.recover_after_scans = 2;
  return p;
}

constexpr ScanReturns kGood{100, 80, 2};
constexpr ScanReturns kEmpty{100, 0, 0};
constexpr ScanReturns kCovered{100, 100, 90};

TEST(ScanReturns, CountsValidAndNearFieldReturns) {
  const std::vector<float> r{kNaN, 0.0F, kInf, -1.0F, 0.05F, 0.1F, 0.11F, 5.0F};
  const ScanReturns c = count_returns(r, 0.1);
  EXPECT_EQ(c.beams, 8U);
  EXPECT_EQ(c.valid, 4U);       // 0.05, 0.1, 0.11, 5.0
  EXPECT_EQ(c.near_field, 2U);  // 0.05 and 0.1 (at most near_field_m)
}

TEST(PlausibilityMonitor, EmptyScansMakeTheSensorBlindAfterTheConfiguredCount) {
  PlausibilityMonitor m(params());
  EXPECT_EQ(m.update(kGood), SensorFault::kNone);
  EXPECT_EQ(m.update(kEmpty), SensorFault::kNone);
  EXPECT_EQ(m.update(kEmpty), SensorFault::kNone);
  EXPECT_EQ(m.update(kEmpty), SensorFault::kTooFewReturns);
  EXPECT_EQ(condition_of(m.fault()), SensorCondition::kBlind);
}

// From the review of issue 11: a lidar blinded from power-on was trusted for its first
// blind_after_scans - 1 scans (and the first one ended the start-up wait) as free space.
TEST(PlausibilityMonitor, BlindFromPowerOnIsBlindAtTheFirstScan) {
  PlausibilityMonitor m(params());
  EXPECT_EQ(m.update(kEmpty), SensorFault::kTooFewReturns);
  PlausibilityMonitor covered(params());
  EXPECT_EQ(covered.update(kCovered), SensorFault::kNearFieldBlocked);
}

TEST(PlausibilityMonitor, ABadStreakInterruptedByAGoodScanStartsOver) {
  PlausibilityMonitor m(params());
  m.update(kGood);
  m.update(kEmpty);
  m.update(kEmpty);
  m.update(kGood);
  m.update(kEmpty);
  EXPECT_EQ(m.update(kEmpty), SensorFault::kNone);
  EXPECT_EQ(m.update(kEmpty), SensorFault::kTooFewReturns);
}

TEST(PlausibilityMonitor, ACoveredWindowIsNearFieldBlocked) {
  PlausibilityMonitor m(params());
  for (int i = 0; i < 3; ++i) m.update(kCovered);
  EXPECT_EQ(m.fault(), SensorFault::kNearFieldBlocked);
  // Just below the fraction: plausible.
  EXPECT_EQ(m.judge(ScanReturns{100, 100, 49}), SensorFault::kNone);
  EXPECT_EQ(m.judge(ScanReturns{100, 100, 50}), SensorFault::kNearFieldBlocked);
}

TEST(PlausibilityMonitor, RecoveryNeedsTheConfiguredGoodScansInARow) {
  PlausibilityMonitor m(params());
  for (int i = 0; i < 3; ++i) m.update(kEmpty);
  ASSERT_EQ(m.fault(), SensorFault::kTooFewReturns);
  EXPECT_EQ(m.update(kGood), SensorFault::kTooFewReturns);
  EXPECT_EQ(m.update(kEmpty), SensorFault::kTooFewReturns);  // the good streak restarts
  EXPECT_EQ(m.update(kGood), SensorFault::kTooFewReturns);
  EXPECT_EQ(m.update(kGood), SensorFault::kNone);
}

TEST(PlausibilityMonitor, TheValidFractionIsABoundOnTheBeams) {
  PlausibilityMonitor m(params());
  EXPECT_EQ(m.judge(ScanReturns{100, 9, 0}), SensorFault::kTooFewReturns);
  EXPECT_EQ(m.judge(ScanReturns{100, 10, 0}), SensorFault::kNone);
  // A scan without beams shows nothing free.
  EXPECT_EQ(m.judge(ScanReturns{0, 0, 0}), SensorFault::kTooFewReturns);
}

TEST(PlausibilityMonitor, ZeroDisablesEachCheck) {
  PlausibilityParams p = params();
  p.min_valid_fraction = 0.0;
  p.near_field_m = 0.0;
  PlausibilityMonitor m(p);
  EXPECT_EQ(m.judge(kEmpty), SensorFault::kNone);
  EXPECT_EQ(m.judge(kCovered), SensorFault::kNone);
}

TEST(SensorCondition, EachCauseHasANameAndACondition) {
  for (std::uint8_t f = 0; f < kSensorFaultCount; ++f) {
    const auto fault = static_cast<SensorFault>(f);
    EXPECT_NE(to_string(fault), "unknown fault") << int{f};
    EXPECT_EQ(condition_of(fault) == SensorCondition::kOk, fault == SensorFault::kNone);
  }
  EXPECT_EQ(condition_of(SensorFault::kContaminated), SensorCondition::kBlind);
  EXPECT_EQ(condition_of(SensorFault::kWrongIdentity), SensorCondition::kFaulted);
}

}  // namespace
}  // namespace safetrack::drivers
