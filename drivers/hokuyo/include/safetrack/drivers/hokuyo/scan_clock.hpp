#pragma once
// Host monotonic time of a Hokuyo scan's first beam from its 24-bit millisecond device stamp.
//
// Three parts (docs/drivers/hokuyo.md, "Time stamps", has the measured errors):
//   1. The device clock reads whole milliseconds: a stamp d means the beam was measured in
//      [d, d + 1) ms, so d + 0.5 ms is used (device microseconds, wrapping at 2^24 * 1000).
//   2. The shared DeviceClockEstimator (drivers/common/device_clock.hpp) maps device time to the
//      earliest host time such data can be received: a sliding-window minimum of
//      (receive - device) with a least-squares drift line, robust to upward network jitter,
//      with wrap-around and warp (jump) detection.
//   3. That floor is not the beam's time: a scan is sent only after the sweep. The latency
//      floor L between the first beam and the earliest reception is either
//        - measured (seeded): at connect, TM1 requests give the true clock offset as an
//          interval (request sent at t0, answer received at t1, device time m in [m, m + 1) ms:
//          host(m) lies in (t0 - 1 ms, t1] for every sample, intersected over all samples);
//          L is then the minimum over the first scans of receive - (d + offset); or
//        - modelled: the sweep from the first to the last requested step plus a configured
//          floor (no TM, or the seed was too uncertain).
//      first beam = estimator(d) - L.
#include <cstdint>
#include <optional>

#include "safetrack/core/types.hpp"
#include "safetrack/drivers/device_clock.hpp"

namespace safetrack::drivers::hokuyo {

/// The TM1 samples of one connection, reduced to an interval for the clock offset.
class TimeAdjustSeed {
 public:
  /// One TM1 exchange: sent at `sent_ns`, answered with `device_ms`, received at `received_ns`.
  /// Samples with received < sent, or whose interval does not overlap the others, are ignored.
  void add(MonoTimeNs sent_ns, MonoTimeNs received_ns, std::uint32_t device_ms);
  void clear() { *this = TimeAdjustSeed{}; }

  int samples() const { return samples_; }
  /// The device time all bounds refer to (the first sample's) [ms, 24 bit].
  std::uint32_t reference_ms() const { return reference_ms_; }
  /// Host time at which the device clock turned to reference_ms(): bounds [ns].
  MonoTimeNs lower_ns() const { return lo_ns_; }
  MonoTimeNs upper_ns() const { return hi_ns_; }
  /// Width of the interval: the seed's uncertainty [ns].
  MonoTimeNs width_ns() const { return hi_ns_ - lo_ns_; }
  /// The interval's midpoint, if any sample was added.
  std::optional<MonoTimeNs> host_at_reference_ns() const;

 private:
  int samples_{0};
  std::uint32_t reference_ms_{0};
  MonoTimeNs lo_ns_{0};
  MonoTimeNs hi_ns_{0};
};

/// Signed difference a - b of two 24-bit millisecond stamps, resolved to the nearest value.
std::int64_t stamp_delta_ms(std::uint32_t a, std::uint32_t b);

class ScanClock {
 public:
  struct Params {
    DeviceClockParams estimator;  ///< tick rate and wrap are set by ScanClock
    int calibration_scans{40};    ///< scans over which a seeded latency floor is measured
    MonoTimeNs max_seed_width_ns{2'000'000};  ///< a wider TM interval is not used [ns]
  };

  struct Stamp {
    MonoTimeNs first_beam_ns{0};  ///< host time of the scan's first beam
    ClockState state{ClockState::kNoSync};
    bool warp{false};    ///< the device clock jumped; this stamp fell back to host time
    bool seeded{false};  ///< the latency floor comes from a TM seed (else from the model)
  };

  explicit ScanClock(const Params& params);

  /// Forgets everything but the counters (at a reconnect: the device may have restarted).
  void reset();
  /// Model of the latency floor: from the first beam to the earliest reception [ns].
  void set_model_latency(MonoTimeNs latency_ns) { model_latency_ns_ = latency_ns; }
  /// Uses a TM seed from this connection (ignored if wider than max_seed_width_ns).
  /// @return whether it is used.
  bool seed(const TimeAdjustSeed& seed);

  /// One received scan: its device stamp and host receive time.
  Stamp on_scan(std::uint32_t stamp_ms, MonoTimeNs received_ns);

  /// The latency floor in use [ns].
  MonoTimeNs latency_ns() const;
  bool seeded() const { return seed_host_ns_.has_value(); }
  ClockStatus status() const { return estimator_.status(); }

 private:
  Params params_;
  DeviceClockEstimator estimator_;
  MonoTimeNs model_latency_ns_{0};
  std::optional<MonoTimeNs> seed_host_ns_;  ///< host time of device time seed_ref_ms_ + 0 ms
  std::uint32_t seed_ref_ms_{0};
  std::uint32_t last_stamp_ms_{0};
  std::int64_t ms_since_seed_{0};  ///< unwrapped device ms of the last scan since the seed
  std::optional<MonoTimeNs> measured_latency_ns_;
  int calibration_left_{0};
};

}  // namespace safetrack::drivers::hokuyo
