#pragma once
// What the daemon's sensor thread asks of every driver. The thread owns timing, the ring and the
// staleness checks; a driver only turns its device (or simulation) into obstacle points in the
// robot frame, written straight into the ring slot it is handed.
#include <cstdint>
#include <limits>
#include <span>
#include <string_view>

#include "safetrack/core/types.hpp"
#include "safetrack/drivers/sensor_condition.hpp"

namespace safetrack::drivers {

struct AcquireResult {
  enum class Status : std::uint8_t {
    kBatch,   ///< a new batch: `point_count` points written, stamped `stamp_ns`
    kNoData,  ///< nothing new this period (not a fault by itself; staleness decides)
    kFault,   ///< device error; counted and reported
  };
  Status status{Status::kNoData};
  std::uint32_t point_count{0};
  MonoTimeNs stamp_ns{0};
  /// kBatch: host monotonic kernel receive time (SO_TIMESTAMPNS) of the socket read that
  /// completed this batch's telegram (frame); 0 when the device has no socket (simulated).
  MonoTimeNs received_ns{0};
  bool truncated{false};  ///< more points than fitted into the slot; the rest were dropped
  /// Depth cameras: minimum distance from the monitored manipulator links (padded) to this
  /// batch's obstacle points [m]. NaN = not computed (no robot model, disabled, no frame, not a
  /// depth driver); +inf = no obstacle point within the monitor's max_distance_m.
  float close_range_min_distance_m{std::numeric_limits<float>::quiet_NaN()};
  /// Depth cameras with a robot model: robot pixels in view (removed, or left in the residual
  /// band), and those of them that do not fit the model (left in the self-filter's residual band
  /// just outside the padding, or removed farther off the surface than its fit tolerance): the
  /// run-time calibration check's evidence. Both 0 otherwise.
  std::uint32_t robot_pixels{0};
  std::uint32_t robot_misfit_pixels{0};
  /// The sensor's condition after this call and its cause, with every status (also kBatch:
  /// a blind lidar still delivers its few points). Held until a scan shows the cause is gone.
  SensorCondition condition{SensorCondition::kOk};
  SensorFault fault{SensorFault::kNone};
  /// Names the cause further: the sFA code (kDeviceError, SICK), the two status characters
  /// (Hokuyo, first char in the high byte), the status bytes (kDeviceStatus, kContaminated).
  std::uint32_t fault_detail{0};
};

struct DriverCounters {
  std::uint64_t batches{0};
  std::uint64_t faults{0};  ///< every fault event, also those in a call that delivered a batch
  std::uint64_t malformed{0};
  std::uint64_t reconnects{0};
  std::uint64_t truncated{0};
  /// Scan telegrams (frames) the driver received and decoded, delivered or not.
  std::uint64_t telegrams{0};
  /// Scans the driver dropped because a newer one replaced it before acquire() delivered it
  /// (its own queue overflowed). 0 for drivers that deliver every scan.
  std::uint64_t dropped_superseded{0};
};

class SensorDriver {
 public:
  virtual ~SensorDriver() = default;
  virtual SensorKind kind() const = 0;
  /// Called by the sensor thread when wait_fd() is readable, when has_buffered_scan() says so,
  /// and at least once per period of the sensor's rate (the driver's timeouts run here).
  /// Delivers at most ONE batch, the oldest undelivered one; further complete telegrams stay
  /// buffered for the next call. Bounded: never blocks, never loops without limit.
  /// @return kFault if the device misbehaved; the thread counts it and goes on.
  virtual AcquireResult acquire(MonoTimeNs now_ns, std::span<ObstaclePoint> out) = 0;
  virtual DriverCounters counters() const = 0;
  /// The descriptor the sensor thread may wait on (poll POLLIN) for the device's next bytes, or
  /// -1: none now (not connected, or a device without one), then the thread calls acquire() on
  /// its period. May change after every acquire() (reconnects).
  virtual int wait_fd() const { return -1; }
  /// True when acquire() may deliver a batch without new bytes from wait_fd() (a complete
  /// telegram is still buffered in the driver): the thread calls acquire() again at once.
  virtual bool has_buffered_scan() const { return false; }
};

}  // namespace safetrack::drivers
