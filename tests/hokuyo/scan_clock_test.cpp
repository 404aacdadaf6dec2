// Scan time stamps (drivers/hokuyo/scan_clock.hpp) on a synthetic device whose true beam times
// are known: 24-bit wrap-around, TM seeding, drift, jitter, clock jumps.
#include "safetrack/drivers/hokuyo/scan_clock.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>

#include "safetrack/drivers/hokuyo/scip.hpp"

namespace safetrack::drivers::hokuyo {
namespace {

constexpr MonoTimeNs kMs = 1'000'000;

/// A device clock: device ms = start + (host - epoch) * (1 + drift), 24 bit.
struct SyntheticDevice {
  MonoTimeNs epoch_ns{5'000'000'000};
  double start_ms{0.0};
  double drift_ppm{0.0};

  double device_ms(MonoTimeNs host_ns) const {
    return start_ms + 1e-6 * static_cast<double>(host_ns - epoch_ns) * (1.0 + drift_ppm * 1e-6);
  }
  std::uint32_t stamp(MonoTimeNs host_ns) const {
    const auto ms = static_cast<std::int64_t>(std::floor(device_ms(host_ns)));
    return static_cast<std::uint32_t>(ms % kTimestampModulus);
  }
};

struct ErrorStats {
  double max_abs_ms{0.0};
  double sum_abs_ms{0.0};
  int n{0};
  double mean_abs_ms() const { return n > 0 ? sum_abs_ms / n : 0.0; }
};

/// Streams `scans` scans at `period_ns` and returns the first-beam error after `skip` scans.
ErrorStats stream(ScanClock& clock, const SyntheticDevice& dev, MonoTimeNs start_ns, int scans,
                  MonoTimeNs period_ns, MonoTimeNs latency_ns, std::uint64_t seed, int skip = 80,
                  bool* any_warp = nullptr) {
  std::mt19937_64 rng(seed);
  std::exponential_distribution<double> jitter(1.0 / 0.3);  // mean 0.3 ms, only upwards
  ErrorStats e;
  for (int k = 0; k < scans; ++k) {
    const MonoTimeNs beam = start_ns + k * period_ns;
    const MonoTimeNs rx = beam + latency_ns + static_cast<MonoTimeNs>(jitter(rng) * 1e6);
    const ScanClock::Stamp s = clock.on_scan(dev.stamp(beam), rx);
    if (s.warp && any_warp != nullptr) *any_warp = true;
    if (k < skip) continue;
    const double err = 1e-6 * static_cast<double>(s.first_beam_ns - beam);
    e.max_abs_ms = std::max(e.max_abs_ms, std::abs(err));
    e.sum_abs_ms += std::abs(err);
    ++e.n;
  }
  return e;
}

// Differences of 24-bit stamps resolve the wrap to the nearest value.
TEST(ScanClock, StampDeltaUnwraps) {
  EXPECT_EQ(stamp_delta_ms(5, kTimestampModulus - 5), 10);
  EXPECT_EQ(stamp_delta_ms(kTimestampModulus - 5, 5), -10);
  EXPECT_EQ(stamp_delta_ms(1000, 25), 975);
}

// TM1 samples at different sub-millisecond phases narrow the offset to a fraction of a ms,
// and the interval always holds the truth, also across a wrap of the device clock.
TEST(ScanClock, TimeAdjustSeedBracketsTheTrueOffset) {
  SyntheticDevice dev;
  dev.start_ms = kTimestampModulus - 3.3;  // wraps during the samples
  TimeAdjustSeed seed;
  MonoTimeNs t = dev.epoch_ns + 100'000;
  for (int i = 0; i < 10; ++i) {
    const MonoTimeNs sent = t;
    const MonoTimeNs answered = sent + 40'000;  // device reads its clock 40 us after sending
    const MonoTimeNs received = sent + 90'000;
    seed.add(sent, received, dev.stamp(answered));
    t += 1'370'000;  // 1.37 ms: the phase moves through the millisecond
  }
  ASSERT_EQ(seed.samples(), 10);
  // The device clock turned to reference_ms at this host time:
  // (the first answer comes before the wrap, so reference_ms is not wrapped)
  const auto ref_device = static_cast<double>(seed.reference_ms());
  ASSERT_GT(ref_device, dev.start_ms - 1.0);
  const MonoTimeNs truth =
      dev.epoch_ns + static_cast<MonoTimeNs>(std::llround((ref_device - dev.start_ms) * 1e6));
  EXPECT_LE(seed.lower_ns(), truth);
  EXPECT_GE(seed.upper_ns(), truth);
  EXPECT_LT(seed.width_ns(), 250'000);  // a quarter of the 1 ms resolution
}

// A sample that contradicts the others (a delayed answer) is ignored, not trusted.
TEST(ScanClock, TimeAdjustSeedIgnoresContradictions) {
  TimeAdjustSeed seed;
  seed.add(10 * kMs, 10 * kMs + 50'000, 100);
  seed.add(11 * kMs, 11 * kMs + 50'000, 101);
  const MonoTimeNs width = seed.width_ns();
  seed.add(12 * kMs, 12 * kMs + 50'000, 150);  // 49 ms off: impossible
  EXPECT_EQ(seed.samples(), 2);
  EXPECT_EQ(seed.width_ns(), width);
  seed.add(20 * kMs, 19 * kMs, 110);  // received before sent
  EXPECT_EQ(seed.samples(), 2);
}

// Without a seed the modelled latency places the first beam: the error stays within the
// device's 1 ms resolution when the model is right.
TEST(ScanClock, ModelledLatencyKeepsErrorWithinResolution) {
  SyntheticDevice dev;
  ScanClock clock({});
  const MonoTimeNs latency = 19 * kMs;
  clock.set_model_latency(latency);
  const ErrorStats e = stream(clock, dev, dev.epoch_ns + kMs / 3, 2000, 25'000'700, latency, 1);
  EXPECT_LT(e.max_abs_ms, 1.0);
  EXPECT_LT(e.mean_abs_ms(), 0.5);
  EXPECT_FALSE(clock.seeded());
}

// Across the 24-bit wrap-around (about every 4.66 h) the stamps stay continuous.
TEST(ScanClock, WrapAroundIsSeamless) {
  SyntheticDevice dev;
  dev.start_ms = kTimestampModulus - 10'000.0;  // wraps 10 s into the run
  ScanClock clock({});
  const MonoTimeNs latency = 19 * kMs;
  clock.set_model_latency(latency);
  bool warp = false;
  const ErrorStats e =
      stream(clock, dev, dev.epoch_ns + kMs / 3, 1200, 25'000'700, latency, 2, 80, &warp);
  EXPECT_FALSE(warp);
  EXPECT_LT(e.max_abs_ms, 1.0);
  EXPECT_GE(clock.status().wraps, 1U);
}

// A TM seed measures the latency floor: no latency model needed.
TEST(ScanClock, SeedMeasuresTheLatencyFloor) {
  SyntheticDevice dev;
  dev.start_ms = 1234.56;
  TimeAdjustSeed seed;
  MonoTimeNs t = dev.epoch_ns + 10 * kMs;
  for (int i = 0; i < 10; ++i) {
    seed.add(t, t + 80'000, dev.stamp(t + 40'000));
    t += 1'370'000;
  }
  ScanClock clock({});
  clock.set_model_latency(0);  // a wrong model: the seed must override it
  ASSERT_TRUE(clock.seed(seed));
  const MonoTimeNs latency = 19 * kMs;
  const ErrorStats e = stream(clock, dev, t + 7 * kMs, 2000, 25'000'700, latency, 3);
  EXPECT_LT(e.max_abs_ms, 1.2);
  EXPECT_LT(e.mean_abs_ms(), 0.6);
  EXPECT_NEAR(static_cast<double>(clock.latency_ns()), static_cast<double>(latency), 0.8e6);
}

// A seed too wide to help (e.g. no kernel receive stamps) is refused.
TEST(ScanClock, RefusesAWideSeed) {
  TimeAdjustSeed seed;
  seed.add(0, 25 * kMs, 100);
  ScanClock clock({});
  EXPECT_FALSE(clock.seed(seed));
  EXPECT_FALSE(clock.seeded());
}

// A device clock that drifts 100 ppm is followed by the estimator's drift line.
TEST(ScanClock, FollowsDrift) {
  SyntheticDevice dev;
  dev.drift_ppm = 100.0;
  ScanClock clock({});
  const MonoTimeNs latency = 19 * kMs;
  clock.set_model_latency(latency);
  // 120 s: uncorrected, 100 ppm would accumulate 12 ms.
  const ErrorStats e =
      stream(clock, dev, dev.epoch_ns + kMs / 3, 4800, 25'000'700, latency, 4, 1200);
  EXPECT_LT(e.max_abs_ms, 1.5);
  EXPECT_NEAR(std::abs(clock.status().drift_ppm), 100.0, 30.0);
}

// A device clock that jumps back (a device reset) is a warp: flagged, host fallback, no crash,
// and the stamps are good again afterwards.
TEST(ScanClock, ClockJumpIsAWarp) {
  SyntheticDevice dev;
  dev.start_ms = 500'000.0;
  ScanClock clock({});
  const MonoTimeNs latency = 19 * kMs;
  clock.set_model_latency(latency);
  (void)stream(clock, dev, dev.epoch_ns + kMs / 3, 400, 25'000'700, latency, 5);
  SyntheticDevice rebooted = dev;
  rebooted.start_ms = 10.0;
  bool warp = false;
  const ErrorStats e =
      stream(clock, rebooted, dev.epoch_ns + 12'000 * kMs, 400, 25'000'700, latency, 6, 80, &warp);
  EXPECT_TRUE(warp);
  EXPECT_LT(e.max_abs_ms, 1.0);
  EXPECT_GE(clock.status().resets, 1U);
}

}  // namespace
}  // namespace safetrack::drivers::hokuyo
