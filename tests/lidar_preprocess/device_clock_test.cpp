// DeviceClockEstimator on synthetic observations (known truth): jitter, drift, counter wraps
// (u32 microseconds and Hokuyo's 24-bit milliseconds), warps and resets, late bursts; and on the
// real TiM capture's device stamps against its capture times.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "safetrack/drivers/device_clock.hpp"

namespace safetrack::drivers {
namespace {

constexpr MonoTimeNs kSec = 1'000'000'000;

struct Sim {
  double rate_hz{15.0};
  double drift_ppm{0.0};
  double offset_s{1000.0};  ///< host time of device tick 0
  double min_latency_s{0.0005};
  double jitter_s{0.005};  ///< exponential latency above the minimum, this mean
  std::uint64_t start_ticks{3'000'000'000ULL};
  double tick_rate{1e6};
  std::uint64_t wrap{1ULL << 32};
};

/// Feeds n samples; returns the stamp errors (estimate - truth) [s] after `skip` samples.
std::vector<double> run(DeviceClockEstimator& est, const Sim& s, int n, int skip,
                        std::uint64_t seed, int* warps = nullptr) {
  std::mt19937_64 rng(seed);
  std::exponential_distribution<double> lat(1.0 / s.jitter_s);
  std::vector<double> errors;
  for (int k = 0; k < n; ++k) {
    const double t_true = k / s.rate_hz;  // host seconds since the start
    const double dev_s = t_true * (1.0 + s.drift_ppm * 1e-6);
    const auto ticks =
        static_cast<std::uint64_t>(s.start_ticks + std::llround(dev_s * s.tick_rate));
    const double rx = t_true + s.min_latency_s + lat(rng);
    const MonoTimeNs host_true = static_cast<MonoTimeNs>((s.offset_s + t_true) * 1e9);
    const MonoTimeNs host_rx = static_cast<MonoTimeNs>((s.offset_s + rx) * 1e9);
    const ClockSample cs = est.update(s.wrap ? ticks % s.wrap : ticks, host_rx);
    if (warps != nullptr && cs.warp) ++*warps;
    if (k >= skip) errors.push_back(1e-9 * static_cast<double>(cs.host_ns - host_true));
  }
  return errors;
}

double max_abs(const std::vector<double>& v) {
  double m = 0;
  for (double e : v) m = std::max(m, std::abs(e));
  return m;
}

DeviceClockParams micro_params() {
  DeviceClockParams p;
  p.tick_rate_hz = 1e6;
  p.wrap_ticks = 1ULL << 32;
  return p;
}

// Exponential network jitter of 5 ms mean: the estimate stays within the minimum latency plus a
// fraction of a millisecond, far better than any single receive time.
TEST(DeviceClock, RejectsJitter) {
  DeviceClockEstimator est(micro_params());
  const Sim s;
  const auto e = run(est, s, 1500, 150, 1);
  std::printf("5 ms exponential jitter: max |error| %.0f us\n", max_abs(e) * 1e6);
  EXPECT_LT(max_abs(e), 0.0015);
  EXPECT_EQ(est.status().state, ClockState::kTracking);
  EXPECT_EQ(est.status().resets, 0U);
  EXPECT_GT(est.status().latency_mean_s, 0.002);  // the jitter it removed
}

// A device clock 200 ppm fast over 10 minutes (120 ms of divergence): the drift is estimated and
// the error stays small.
TEST(DeviceClock, TracksDrift) {
  DeviceClockEstimator est(micro_params());
  Sim s;
  s.drift_ppm = 200.0;
  s.jitter_s = 0.002;
  const auto e = run(est, s, 9000, 500, 2);
  std::printf("200 ppm drift, 2 ms jitter: max |error| %.0f us, drift %.1f ppm\n", max_abs(e) * 1e6,
              est.status().drift_ppm);
  EXPECT_LT(max_abs(e), 0.0015);
  EXPECT_NEAR(est.status().drift_ppm, -200.0, 30.0);  // host per device second: -drift
}

// The u32 microsecond counter wraps (start 2 s before 2^32): no warp, no error jump.
TEST(DeviceClock, UnwrapsU32Microseconds) {
  DeviceClockEstimator est(micro_params());
  Sim s;
  s.start_ticks = (1ULL << 32) - 2'000'000;
  int warps = 0;
  const auto e = run(est, s, 600, 60, 3, &warps);
  EXPECT_EQ(warps, 0);
  EXPECT_LT(max_abs(e), 0.0015);
  EXPECT_EQ(est.status().wraps, 1U);
}

// Hokuyo's 24-bit millisecond counter (wraps every 4.66 h) at 40 Hz, wrapping mid-run.
TEST(DeviceClock, UnwrapsHokuyo24BitMilliseconds) {
  DeviceClockParams p;
  p.tick_rate_hz = 1e3;
  p.wrap_ticks = 1ULL << 24;
  DeviceClockEstimator est(p);
  Sim s;
  s.rate_hz = 40.0;
  s.tick_rate = 1e3;
  s.wrap = 1ULL << 24;
  s.start_ticks = (1ULL << 24) - 5000;
  s.jitter_s = 0.003;
  int warps = 0;
  const auto e = run(est, s, 2000, 200, 4, &warps);
  EXPECT_EQ(warps, 0);
  EXPECT_LT(max_abs(e), 0.002);  // 1 ms quantisation
  EXPECT_GE(est.status().wraps, 1U);
}

// The device clock jumps back (a reset, e.g. a firmware restart) and later jumps ahead: each is
// detected as a warp, the sample is stamped with its receive time (kReset), then tracking
// resumes. Never a crash, never a stamp in the future of its reception.
TEST(DeviceClock, DetectsWarpsAndFallsBack) {
  DeviceClockEstimator est(micro_params());
  std::vector<ClockSample> out;
  MonoTimeNs host = 500 * kSec;
  std::uint64_t dev = 1'000'000'000;
  const auto step = [&](std::int64_t dev_jump_us) {
    host += kSec / 20;
    dev = static_cast<std::uint64_t>(static_cast<std::int64_t>(dev) + 50'000 + dev_jump_us);
    out.push_back(est.update(dev % (1ULL << 32), host + 1'000'000));
    EXPECT_LE(out.back().host_ns, host + 1'000'000);
  };
  for (int k = 0; k < 50; ++k) step(0);
  EXPECT_EQ(out.back().state, ClockState::kTracking);
  step(-600'000'000);  // back by 10 minutes
  EXPECT_TRUE(out.back().warp);
  EXPECT_EQ(out.back().state, ClockState::kReset);
  EXPECT_EQ(out.back().host_ns, host + 1'000'000);  // host-time fallback
  for (int k = 0; k < 10; ++k) step(0);
  EXPECT_EQ(out.back().state, ClockState::kTracking);
  step(+5'000'000);  // ahead by 5 s: the event would be in the future of its reception
  EXPECT_TRUE(out.back().warp);
  EXPECT_EQ(est.status().resets, 2U);
  // Stamps jumping to garbage (e.g. 0xFFFFFFFF) are a warp, not an exception.
  out.push_back(est.update(0xFFFFFFFFULL, host + kSec));
  EXPECT_LE(out.back().host_ns, host + kSec);
}

// A clock that stops (device stamps frozen while data keeps coming) shows up as late samples in a
// row and resets the estimator instead of stamping everything ever later.
TEST(DeviceClock, FrozenClockResets) {
  auto p = micro_params();
  p.max_latency_s = 0.2;
  p.late_samples_for_warp = 5;
  DeviceClockEstimator est(p);
  MonoTimeNs host = 10 * kSec;
  std::uint64_t dev = 5'000'000;
  for (int k = 0; k < 40; ++k) {
    host += kSec / 10;
    dev += 100'000;
    (void)est.update(dev, host);
  }
  int warps = 0;
  for (int k = 0; k < 20; ++k) {
    host += kSec / 10;
    dev += 1;  // frozen
    warps += est.update(dev, host).warp ? 1 : 0;
  }
  EXPECT_GE(warps, 1);
}

// to_host() maps another counter value (a scan's first beam, a few ms before the observed
// transmission) with the same offset, across a wrap too.
TEST(DeviceClock, ToHostNearLastObservation) {
  DeviceClockEstimator est(micro_params());
  EXPECT_EQ(est.to_host(123), 0);
  const std::uint64_t tx = (1ULL << 32) - 1000;  // 1 ms before the wrap
  (void)est.update(tx, 100 * kSec);
  EXPECT_EQ(est.to_host(tx), 100 * kSec);
  EXPECT_EQ(est.to_host(tx - 6000), 100 * kSec - 6'000'000);
  EXPECT_EQ(est.to_host(500), 100 * kSec + 1'500'000);  // after the wrap
}

// The real TiM capture: device transmission times against the capture's receive times. Over 16
// scans (1 s) the latency above the floor is small and no warp is seen.
TEST(DeviceClock, RealTimCapture) {
  // Device transmission stamps of the 16 telegrams (read from the bytes, see
  // tests/sick/scan_data_test.cpp) and the capture time of each telegram's last segment.
  const std::uint32_t tx_us[16] = {3014139433, 3014206356, 3014272880, 3014339488,
                                   3014406267, 3014472933, 3014539487, 3014606208,
                                   3014672850, 3014739399, 3014806158, 3014872890,
                                   3014940299, 3015006809, 3015072962, 3015139548};
  std::ifstream f(std::string(SAFETRACK_SICK_TEST_DATA_DIR) + "/tim-colab-16-scans.segments.csv");
  ASSERT_TRUE(f.good());
  std::string line;
  std::getline(f, line);
  std::vector<MonoTimeNs> last_segment;
  while (std::getline(f, line)) {
    std::stringstream ss(line);
    std::string off, len, ts;
    std::getline(ss, off, ',');
    std::getline(ss, len, ',');
    std::getline(ss, ts, ',');
    if ((std::stoull(off) + std::stoull(len)) % 3374 == 0) last_segment.push_back(std::stoll(ts));
  }
  ASSERT_EQ(last_segment.size(), 16U);
  DeviceClockEstimator est(micro_params());
  double max_latency = 0;
  for (int k = 0; k < 16; ++k) {
    const ClockSample cs = est.update(tx_us[k], last_segment[k]);
    EXPECT_FALSE(cs.warp) << k;
    max_latency = std::max(max_latency, cs.latency_s);
  }
  // The receive times jitter by well under a millisecond on this capture.
  EXPECT_LT(max_latency, 0.001);
  EXPECT_EQ(est.status().resets, 0U);
}

}  // namespace
}  // namespace safetrack::drivers
