#include "safetrack/drivers/device_clock.hpp"

#include <algorithm>
#include <cmath>

namespace safetrack::drivers {

DeviceClockEstimator::DeviceClockEstimator(const DeviceClockParams& params) : params_(params) {
  params_.buckets = std::clamp(params_.buckets, 2, kMaxClockBuckets);
  if (!(params_.tick_rate_hz > 0.0)) params_.tick_rate_hz = 1.0e6;
  if (!(params_.window_s > 0.0)) params_.window_s = 20.0;
  bucket_s_ = params_.window_s / params_.buckets;
  params_.warmup_samples = std::max(params_.warmup_samples, 1);
  params_.late_samples_for_warp = std::max(params_.late_samples_for_warp, 1);
}

void DeviceClockEstimator::reset() {
  have_origin_ = false;
  bucket_count_ = 0;
  a_ = b_ = d_ref_ = 0.0;
  late_run_ = 0;
  status_.state = ClockState::kNoSync;
  status_.samples = 0;
  status_.drift_ppm = 0.0;
}

std::int64_t DeviceClockEstimator::tick_delta(std::uint64_t raw) const {
  const std::uint64_t wrap = params_.wrap_ticks;
  if (wrap == 0) return static_cast<std::int64_t>(raw - last_raw_);
  const std::uint64_t fwd = (raw % wrap + wrap - last_raw_ % wrap) % wrap;  // forward distance
  return fwd <= wrap / 2 ? static_cast<std::int64_t>(fwd)
                         : static_cast<std::int64_t>(fwd) - static_cast<std::int64_t>(wrap);
}

ClockSample DeviceClockEstimator::restart(std::uint64_t raw, MonoTimeNs host_ns, bool warp) {
  const std::uint64_t resets = status_.resets + (warp ? 1 : 0);
  reset();
  status_.resets = resets;
  have_origin_ = true;
  last_raw_ = raw;
  ticks_ = 0;
  host_origin_ns_ = host_ns;
  buckets_[0] = Bucket{0, 0.0, 0.0};
  bucket_count_ = 1;
  a_ = 0.0;
  b_ = 0.0;
  d_ref_ = 0.0;
  status_.samples = 1;
  status_.state = ClockState::kReset;
  status_.offset_s = 0.0;
  return ClockSample{host_ns, ClockState::kReset, 0.0, warp};
}

void DeviceClockEstimator::refit() {
  // Slope: least squares through the minima of the completed buckets (the newest one is still
  // filling and its minimum is not yet representative). Offset: the line is then lowered until
  // it touches the lowest minimum of all buckets, the newest included: every observation is an
  // upper bound of the true offset, so the model must not lie above any of them.
  const int n = bucket_count_;
  const int done = n - 1;
  const bool tracking = status_.samples >= static_cast<std::uint64_t>(params_.warmup_samples);
  double b = 0.0;
  double md = buckets_[n - 1].d_s;
  if (tracking && done >= 2) {
    double sd = 0.0, so = 0.0;
    for (int i = 0; i < done; ++i) {
      sd += buckets_[i].d_s;
      so += buckets_[i].o_s;
    }
    md = sd / done;
    const double mo = so / done;
    double sdd = 0.0, sdo = 0.0;
    for (int i = 0; i < done; ++i) {
      const double dd = buckets_[i].d_s - md;
      sdd += dd * dd;
      sdo += dd * (buckets_[i].o_s - mo);
    }
    if (sdd > 0.0) b = sdo / sdd;
  }
  const double max_b = params_.max_drift_ppm * 1e-6;
  b = std::clamp(b, -max_b, max_b);
  double a = buckets_[0].o_s - b * (buckets_[0].d_s - md);
  for (int i = 1; i < n; ++i) a = std::min(a, buckets_[i].o_s - b * (buckets_[i].d_s - md));
  a_ = a;
  b_ = b;
  d_ref_ = md;
}

ClockSample DeviceClockEstimator::update(std::uint64_t raw, MonoTimeNs host_ns) {
  if (params_.wrap_ticks != 0) raw %= params_.wrap_ticks;
  if (!have_origin_) return restart(raw, host_ns, false);

  const std::int64_t delta = tick_delta(raw);
  if (delta < 0) return restart(raw, host_ns, true);  // device clock ran backwards
  if (params_.wrap_ticks != 0 && raw < last_raw_) ++status_.wraps;
  const std::int64_t ticks = ticks_ + delta;
  const double d = static_cast<double>(ticks) / params_.tick_rate_hz;
  const double h = 1e-9 * static_cast<double>(host_ns - host_origin_ns_);
  const double o = h - d;

  // Residual against the current model: negative = the event lies in the future of its
  // reception (impossible unless the device clock jumped ahead); large positive = late.
  const double residual = o - line(d);
  if (residual < -params_.warp_threshold_s) return restart(raw, host_ns, true);
  if (status_.state == ClockState::kTracking && residual > params_.max_latency_s) {
    if (++late_run_ >= params_.late_samples_for_warp) return restart(raw, host_ns, true);
  } else {
    late_run_ = 0;
  }

  last_raw_ = raw;
  ticks_ = ticks;
  ++status_.samples;

  // Minimum filter per device-time slot.
  const auto slot = static_cast<std::int64_t>(std::floor(d / bucket_s_));
  Bucket& newest = buckets_[bucket_count_ - 1];
  if (slot == newest.slot) {
    if (o < newest.o_s) newest = Bucket{slot, d, o};
  } else {
    if (bucket_count_ == params_.buckets + 1) {  // window full: drop the oldest
      for (int i = 1; i < bucket_count_; ++i) buckets_[i - 1] = buckets_[i];
      --bucket_count_;
    }
    buckets_[bucket_count_++] = Bucket{slot, d, o};
  }
  refit();

  const double event_h = std::min(h, d + line(d));
  const double latency = h - event_h;
  const auto event_ns = host_origin_ns_ + static_cast<MonoTimeNs>(std::llround(event_h * 1e9));
  status_.state = status_.samples >= static_cast<std::uint64_t>(params_.warmup_samples)
                      ? ClockState::kTracking
                      : ClockState::kWarmingUp;
  status_.offset_s = event_h - d;
  status_.drift_ppm = b_ * 1e6;
  status_.latency_mean_s += (latency - status_.latency_mean_s) * 0.05;
  return ClockSample{event_ns, status_.state, latency, false};
}

MonoTimeNs DeviceClockEstimator::to_host(std::uint64_t raw) const {
  if (!have_origin_) return 0;
  if (params_.wrap_ticks != 0) raw %= params_.wrap_ticks;
  const double d_last = static_cast<double>(ticks_) / params_.tick_rate_hz;
  const double d = static_cast<double>(ticks_ + tick_delta(raw)) / params_.tick_rate_hz;
  // The offset of the last observation (clamped to its receive time), carried by the drift.
  const double o = status_.offset_s + b_ * (d - d_last);
  return host_origin_ns_ + static_cast<MonoTimeNs>(std::llround((d + o) * 1e9));
}

ClockStatus DeviceClockEstimator::status() const {
  return status_;
}

}  // namespace safetrack::drivers
