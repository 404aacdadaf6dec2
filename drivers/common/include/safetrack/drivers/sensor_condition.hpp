#pragma once
// Why a sensor cannot be trusted, as every driver reports it with each acquire(): the daemon
// stores it for the fail-safe policy and names it in health and the log. A driver keeps its last
// condition until a scan shows it is gone, so a sensor that is down stays named while it
// reconnects, and "stale" alone never has to explain an outage.
#include <cstdint>
#include <string_view>

namespace safetrack::drivers {

enum class SensorCondition : std::uint8_t {
  kOk = 0,
  kBlind = 1,    ///< data arrives, but too little of it (or a dirty window) to be trusted
  kFaulted = 2,  ///< no usable data: the device or the connection failed
};

enum class SensorFault : std::uint8_t {
  kNone = 0,
  kConnectionRefused = 1,     ///< host reachable, port closed or taken by another client
  kTimeout = 2,               ///< TCP connect or a start-up answer did not come in time
  kConnectFailed = 3,         ///< host unreachable, name not resolved, no socket
  kConnectionLost = 4,        ///< the device closed or reset the connection, or a send failed
  kLoginRejected = 5,         ///< SICK SetAccessMode refused
  kCommandRejected = 6,       ///< a start-up command answered "failed"
  kDeviceError = 7,           ///< SICK sFA <code>; Hokuyo error status to a command (detail: code)
  kDeviceStatus = 8,          ///< the device's own error status in its scans (detail: status)
  kContaminated = 9,          ///< the device reports its window contaminated (error level)
  kWrongIdentity = 10,        ///< the device names itself as something else than configured
  kProtocolError = 11,        ///< bytes arrive, but no valid telegram/reply of the protocol
  kTooManyBeams = 12,         ///< the device sends more beams than the driver's max_beams
  kBadDeviceParameters = 13,  ///< the device's scan geometry is unusable (Hokuyo PP)
  kConfigError = 14,          ///< the driver's configuration is invalid: it never connects
  kNoData = 15,               ///< connected and subscribed, but scans never came or stopped
  kTooFewReturns = 16,        ///< blind: too few valid returns for several scans in a row
  kNearFieldBlocked = 17,     ///< blind: most returns inside the near field (covered window)
};
inline constexpr std::uint8_t kSensorFaultCount = 18;

std::string_view to_string(SensorCondition c);
/// A short phrase naming the cause, e.g. "connection refused".
std::string_view to_string(SensorFault f);

/// The condition a cause puts a sensor in: blinding causes -> kBlind, kNone -> kOk, else kFaulted.
constexpr SensorCondition condition_of(SensorFault f) {
  switch (f) {
    case SensorFault::kNone:
      return SensorCondition::kOk;
    case SensorFault::kTooFewReturns:
    case SensorFault::kNearFieldBlocked:
    case SensorFault::kContaminated:
      return SensorCondition::kBlind;
    default:
      return SensorCondition::kFaulted;
  }
}

}  // namespace safetrack::drivers
