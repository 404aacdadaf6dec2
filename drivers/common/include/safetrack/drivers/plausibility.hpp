#pragma once
// Per-sensor plausibility of planar scans: a lidar whose window is covered, dazzled or pointed
// at the sky still sends fresh scans, but they hold no (or only near-field) returns, which the
// grid would read as free space. This unit turns each scan's return counts into a condition
// with its cause; each lidar driver feeds it and reports the result with its batches.
//
// Pure and allocation-free: counts in, fault out. A cause is set after `blind_after_scans` bad
// scans in a row and cleared after `recover_after_scans` good scans in a row.
#include <cstdint>
#include <span>

#include "safetrack/core/param_archive.hpp"
#include "safetrack/drivers/sensor_condition.hpp"

namespace safetrack::drivers {

struct PlausibilityParams {
  /// A scan with fewer valid returns than this fraction of its beams is bad; 0 disables.
  double min_valid_fraction{0.1};
  /// Returns at or closer than this are near-field [m]; 0 disables the near-field check.
  double near_field_m{0.1};
  /// A scan with at least this fraction of its beams in the near field is bad.
  double max_near_field_fraction{0.5};
  int blind_after_scans{5};    ///< bad scans in a row before the sensor is blind
  int recover_after_scans{5};  ///< good scans in a row before it is trusted again

  template <typename Archive>
  void serialize(Archive& a) {
    a("min_valid_fraction", min_valid_fraction, Bounds{0.0, 1.0},
      "a scan with fewer valid returns than this fraction of its beams is implausible; "
      "0 disables the check");
    a("near_field_m", near_field_m, Bounds{0.0, 10.0},
      "returns at or closer than this are near-field (a covered or fogged window); 0 "
      "disables the check [m]");
    a("max_near_field_fraction", max_near_field_fraction, Bounds{0.0, 1.0, Bounds::kOpenMin},
      "a scan with at least this fraction of its beams in the near field is implausible");
    a("blind_after_scans", blind_after_scans, Bounds{1, 1000},
      "implausible scans in a row before the sensor is blind (fail-safe when required)");
    a("recover_after_scans", recover_after_scans, Bounds{1, 1000},
      "plausible scans in a row before a blind sensor is trusted again");
  }
};

/// What one scan returned.
struct ScanReturns {
  std::uint32_t beams{0};
  std::uint32_t valid{0};       ///< finite, positive ranges (a real return)
  std::uint32_t near_field{0};  ///< valid and at most near_field_m
};

/// Counts the returns of `ranges_m` (NaN, 0, inf, negative: no return).
ScanReturns count_returns(std::span<const float> ranges_m, double near_field_m);

class PlausibilityMonitor {
 public:
  explicit PlausibilityMonitor(const PlausibilityParams& params) : params_(params) {}

  /// Judges one scan. @return the current cause: kNone, kTooFewReturns or kNearFieldBlocked.
  /// Until the first plausible scan an implausible one is a cause at once; after it, only
  /// blind_after_scans of them in a row.
  SensorFault update(const ScanReturns& scan);
  /// The cause of this scan alone (no streak).
  SensorFault judge(const ScanReturns& scan) const;
  SensorFault fault() const { return current_; }
  const PlausibilityParams& params() const { return params_; }

 private:
  PlausibilityParams params_;
  SensorFault current_{SensorFault::kNone};
  SensorFault streak_fault_{SensorFault::kNone};
  int bad_streak_{0};
  int good_streak_{0};
  bool trusted_once_{false};  ///< a plausible scan has been seen since start
};

}  // namespace safetrack::drivers
