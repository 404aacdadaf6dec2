#include "safetrack/drivers/plausibility.hpp"

#include <cmath>

namespace safetrack::drivers {

ScanReturns count_returns(std::span<const float> ranges_m, double near_field_m) {
  ScanReturns r;
  r.beams = static_cast<std::uint32_t>(ranges_m.size());
  const auto near = static_cast<float>(near_field_m);
  for (const float v : ranges_m) {
    if (!std::isfinite(v) || !(v > 0.0F)) continue;
    ++r.valid;
    if (v <= near) ++r.near_field;
  }
  return r;
}

SensorFault PlausibilityMonitor::judge(const ScanReturns& s) const {
  const double beams = static_cast<double>(s.beams);
  // A scan without beams carries nothing: it cannot show the sector is free.
  if (s.beams == 0) return SensorFault::kTooFewReturns;
  if (params_.near_field_m > 0.0 &&
      static_cast<double>(s.near_field) >= params_.max_near_field_fraction * beams) {
    return SensorFault::kNearFieldBlocked;
  }
  if (static_cast<double>(s.valid) < params_.min_valid_fraction * beams) {
    return SensorFault::kTooFewReturns;
  }
  return SensorFault::kNone;
}

SensorFault PlausibilityMonitor::update(const ScanReturns& scan) {
  const SensorFault f = judge(scan);
  if (f != SensorFault::kNone) {
    good_streak_ = 0;
    ++bad_streak_;
    streak_fault_ = f;
    // Never trusted yet (a lidar blinded from power-on): no grace of blind_after_scans, or its
    // first scans would count as free space.
    if (!trusted_once_ || bad_streak_ >= params_.blind_after_scans) current_ = streak_fault_;
  } else {
    bad_streak_ = 0;
    ++good_streak_;
    if (current_ != SensorFault::kNone && good_streak_ >= params_.recover_after_scans) {
      current_ = SensorFault::kNone;
    }
    if (current_ == SensorFault::kNone) trusted_once_ = true;
  }
  return current_;
}

}  // namespace safetrack::drivers
