#pragma once
// What a sensor thread reports about its driver's condition (SensorThreadCounters::condition,
// fault, fault_detail), read back and put into words for health and the log (publisher thread).
#include <atomic>
#include <cstdint>
#include <string>

#include "safetrack/daemon/config.hpp"
#include "safetrack/drivers/sensor_condition.hpp"
#include "safetrack/ipc/dds/messages.hpp"

namespace safetrack::daemon {

struct SensorReport {
  drivers::SensorCondition condition{drivers::SensorCondition::kOk};
  drivers::SensorFault fault{drivers::SensorFault::kNone};
  std::uint32_t detail{0};
};

/// Decodes the stored numbers; a value outside the enums reads as faulted (fail closed).
SensorReport decode_sensor_report(std::uint8_t condition, std::uint8_t fault, std::uint32_t detail);

/// The cause in words, with the device's own code where it has one, e.g.
/// "device error answer: sFA code 1 (method access denied)" or "device error status: 00 01".
std::string sensor_cause(const SensorConfig& sensor, const SensorReport& report);

}  // namespace safetrack::daemon
