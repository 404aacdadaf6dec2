#pragma once
// Device clock -> host monotonic time, for sensors that stamp their data with their own
// free-running counter (SICK: u32 microseconds since power-on; Hokuyo SCIP: 24-bit milliseconds
// that wrap).
//
// Method (documented with measured errors in docs/drivers/sick.md, "Time stamps"):
//   * Each observation is a pair (device ticks of an event, host monotonic time the event's data
//     was received). The counter is unwrapped into a 64-bit tick count (wrap_ticks), converted to
//     device seconds d, and the apparent offset o = host_receive - d is formed. o is the true clock
//     offset plus a transport latency that is never negative and jitters upwards.
//   * The device-time axis is cut into `buckets` slots of window_s / buckets seconds. Each slot
//     keeps its minimum o (the least-delayed sample): a sliding-window minimum filter, O(1) memory.
//   * A least-squares line through the slot minima gives offset and drift (clamped to
//     max_drift_ppm); the event's host time is d + line(d), never later than its receive time.
//   * Warps: a device clock that runs backwards (beyond a wrap), or that puts an event more than
//     warp_threshold_s in the future of its receive time, or `late_samples_for_warp` samples in a
//     row that arrive more than max_latency_s after the line, reset the estimator. The sample that
//     caused the reset is stamped with its host receive time and flagged kReset (host fallback).
//
// Not thread-safe; update() and to_host() never allocate and never throw.
#include <array>
#include <cstdint>

#include "safetrack/core/param_archive.hpp"
#include "safetrack/core/types.hpp"

namespace safetrack::drivers {

struct DeviceClockParams {
  double tick_rate_hz{1.0e6};     ///< device ticks per second (1e6: microseconds, 1e3: ms)
  std::uint64_t wrap_ticks{0};    ///< the counter wraps to 0 at this value; 0 = never wraps
  double window_s{20.0};          ///< length of the sliding minimum window [s]
  int buckets{8};                 ///< the window's slots (2..kMaxClockBuckets)
  double max_drift_ppm{1000.0};   ///< drift estimates are clamped to +-this [ppm]
  double warp_threshold_s{0.05};  ///< an event this far in the future of its reception = warp [s]
  double max_latency_s{1.0};      ///< a sample this late relative to the line is "late" [s]
  int late_samples_for_warp{10};  ///< this many late samples in a row = warp (clock slowed/stuck)
  int warmup_samples{5};          ///< samples after a reset before the state is kTracking

  template <typename Archive>
  void serialize(Archive& a) {
    a("window_s", window_s, Bounds{0.1, 3600.0}, "sliding window of the minimum filter [s]");
    a("warp_threshold_s", warp_threshold_s, Bounds{0.0, 100.0, Bounds::kOpenMin},
      "a device stamp this far ahead of its reception means the device clock jumped [s]");
    a("max_latency_s", max_latency_s, Bounds{0.0, 100.0, Bounds::kOpenMin},
      "a sample this late relative to the clock model counts as late [s]");
    a("max_drift_ppm", max_drift_ppm, Bounds{0.0, 100000.0},
      "the estimated drift of the device clock is clamped to this [ppm]");
  }
};

inline constexpr int kMaxClockBuckets = 32;

enum class ClockState : std::uint8_t {
  kNoSync,     ///< no observation yet
  kReset,      ///< first sample after start or a warp: stamped with its host receive time
  kWarmingUp,  ///< fewer than warmup_samples since the reset: offset only, no drift yet
  kTracking,   ///< offset and drift estimated from the window
};

/// Result of one observation.
struct ClockSample {
  MonoTimeNs host_ns{0};  ///< estimated host time of the observed event
  ClockState state{ClockState::kNoSync};
  double latency_s{0.0};  ///< receive time minus estimated event time (>= 0) [s]
  bool warp{false};       ///< this sample caused a reset (clock jumped or was reset)
};

struct ClockStatus {
  ClockState state{ClockState::kNoSync};
  double offset_s{0.0};        ///< host - device at the last observation, latency removed [s]
  double drift_ppm{0.0};       ///< d(host - device)/d(device): -200 = device 200 ppm fast [ppm]
  double latency_mean_s{0.0};  ///< running mean of latency_s (jitter above the floor) [s]
  std::uint64_t samples{0};    ///< observations since the last reset
  std::uint64_t resets{0};     ///< warps detected (not counting the first sample)
  std::uint64_t wraps{0};      ///< counter wrap-arounds unwrapped
};

class DeviceClockEstimator {
 public:
  explicit DeviceClockEstimator(const DeviceClockParams& params);

  /// One observation: the device counter of an event and the host time its data was received.
  ClockSample update(std::uint64_t device_ticks, MonoTimeNs host_receive_ns);

  /// Host time of another device counter value near the last observation (e.g. the first beam of
  /// a scan whose transmission time was observed). Wraps are resolved to the nearest value.
  /// Before any observation returns 0.
  MonoTimeNs to_host(std::uint64_t device_ticks) const;

  /// Forgets everything (the next sample is a reset); counters are kept.
  void reset();

  ClockStatus status() const;
  const DeviceClockParams& params() const { return params_; }

 private:
  struct Bucket {
    std::int64_t slot{0};
    double d_s{0.0};  ///< device time of the bucket's minimum [s since origin]
    double o_s{0.0};  ///< minimum apparent offset [s]
  };

  /// Signed tick difference raw - last_raw_, resolving a wrap to the nearest interpretation.
  std::int64_t tick_delta(std::uint64_t raw) const;
  double line(double d_s) const { return a_ + b_ * (d_s - d_ref_); }
  void refit();
  ClockSample restart(std::uint64_t raw, MonoTimeNs host_ns, bool warp);

  DeviceClockParams params_;
  double bucket_s_{1.0};
  bool have_origin_{false};
  std::uint64_t last_raw_{0};
  std::int64_t ticks_{0};         ///< unwrapped ticks of the last observation since the origin
  MonoTimeNs host_origin_ns_{0};  ///< host time of the first sample since the reset
  std::array<Bucket, kMaxClockBuckets> buckets_{};
  int bucket_count_{0};  ///< used entries of buckets_, oldest first
  double a_{0.0}, b_{0.0}, d_ref_{0.0};
  int late_run_{0};
  ClockStatus status_;
};

}  // namespace safetrack::drivers
