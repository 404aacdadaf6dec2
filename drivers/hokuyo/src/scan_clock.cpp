#include "safetrack/drivers/hokuyo/scan_clock.hpp"

#include <algorithm>

#include "safetrack/drivers/hokuyo/scip.hpp"

namespace safetrack::drivers::hokuyo {

namespace {
constexpr MonoTimeNs kMsNs = 1'000'000;
constexpr MonoTimeNs kHalfMsNs = 500'000;
}  // namespace

std::int64_t stamp_delta_ms(std::uint32_t a, std::uint32_t b) {
  constexpr std::int64_t kWrap = kTimestampModulus;
  std::int64_t d = (static_cast<std::int64_t>(a % kTimestampModulus) -
                    static_cast<std::int64_t>(b % kTimestampModulus)) %
                   kWrap;
  if (d < 0) d += kWrap;
  if (d >= kWrap / 2) d -= kWrap;
  return d;
}

void TimeAdjustSeed::add(MonoTimeNs sent_ns, MonoTimeNs received_ns, std::uint32_t device_ms) {
  if (received_ns < sent_ns) return;
  if (samples_ == 0) {
    reference_ms_ = device_ms % kTimestampModulus;
    lo_ns_ = sent_ns - kMsNs;
    hi_ns_ = received_ns;
    samples_ = 1;
    return;
  }
  const MonoTimeNs delta_ns = stamp_delta_ms(device_ms, reference_ms_) * kMsNs;
  const MonoTimeNs lo = std::max(lo_ns_, sent_ns - kMsNs - delta_ns);
  const MonoTimeNs hi = std::min(hi_ns_, received_ns - delta_ns);
  if (lo > hi) return;  // contradicts the others (e.g. a delayed answer): ignored
  lo_ns_ = lo;
  hi_ns_ = hi;
  ++samples_;
}

std::optional<MonoTimeNs> TimeAdjustSeed::host_at_reference_ns() const {
  if (samples_ == 0) return std::nullopt;
  return lo_ns_ + (hi_ns_ - lo_ns_) / 2;
}

namespace {
DeviceClockParams microsecond_params(DeviceClockParams p) {
  p.tick_rate_hz = 1.0e6;
  p.wrap_ticks = static_cast<std::uint64_t>(kTimestampModulus) * 1000U;
  return p;
}
}  // namespace

ScanClock::ScanClock(const Params& params)
    : params_(params), estimator_(microsecond_params(params.estimator)) {}

void ScanClock::reset() {
  estimator_.reset();
  seed_host_ns_.reset();
  measured_latency_ns_.reset();
  calibration_left_ = 0;
}

bool ScanClock::seed(const TimeAdjustSeed& seed) {
  const std::optional<MonoTimeNs> host = seed.host_at_reference_ns();
  if (!host || seed.width_ns() > params_.max_seed_width_ns) return false;
  seed_host_ns_ = *host;
  seed_ref_ms_ = seed.reference_ms();
  last_stamp_ms_ = seed_ref_ms_;
  ms_since_seed_ = 0;
  measured_latency_ns_.reset();
  calibration_left_ = std::max(params_.calibration_scans, 1);
  return true;
}

MonoTimeNs ScanClock::latency_ns() const {
  return measured_latency_ns_.value_or(model_latency_ns_);
}

ScanClock::Stamp ScanClock::on_scan(std::uint32_t stamp_ms, MonoTimeNs received_ns) {
  stamp_ms %= kTimestampModulus;
  const std::uint64_t ticks = static_cast<std::uint64_t>(stamp_ms) * 1000U + 500U;
  const ClockSample sample = estimator_.update(ticks, received_ns);

  if (sample.warp) {
    // The device clock jumped: the seed no longer describes it. A latency floor measured so
    // far stays valid (it belongs to the device and the link, not to the clock).
    seed_host_ns_.reset();
    calibration_left_ = 0;
  }
  if (seed_host_ns_ && calibration_left_ > 0) {
    ms_since_seed_ += stamp_delta_ms(stamp_ms, last_stamp_ms_);
    last_stamp_ms_ = stamp_ms;
    const MonoTimeNs beam_ns = *seed_host_ns_ + ms_since_seed_ * kMsNs + kHalfMsNs;
    const MonoTimeNs latency = std::max<MonoTimeNs>(received_ns - beam_ns, 0);
    measured_latency_ns_ =
        measured_latency_ns_ ? std::min(*measured_latency_ns_, latency) : latency;
    --calibration_left_;
  }

  Stamp out;
  out.first_beam_ns = sample.host_ns - latency_ns();
  out.state = sample.state;
  out.warp = sample.warp;
  out.seeded = measured_latency_ns_.has_value();
  return out;
}

}  // namespace safetrack::drivers::hokuyo
