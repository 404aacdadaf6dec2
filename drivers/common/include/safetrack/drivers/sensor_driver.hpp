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
  bool truncated{false};  ///< more points than fitted into the slot; the rest were dropped
  /// Depth cameras: minimum distance from the monitored manipulator links (padded) to this
  /// batch's obstacle points [m]. NaN = not computed (no robot model, disabled, no frame, not a
  /// depth driver); +inf = no obstacle point within the monitor's max_distance_m.
  float close_range_min_distance_m{std::numeric_limits<float>::quiet_NaN()};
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
};

class SensorDriver {
 public:
  virtual ~SensorDriver() = default;
  virtual SensorKind kind() const = 0;
  /// Called by the sensor thread once per period. Must return within the period.
  /// @return kFault if the device misbehaved; the thread counts it and goes on.
  virtual AcquireResult acquire(MonoTimeNs now_ns, std::span<ObstaclePoint> out) = 0;
  virtual DriverCounters counters() const = 0;
};

}  // namespace safetrack::drivers
