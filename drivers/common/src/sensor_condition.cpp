#include "safetrack/drivers/sensor_condition.hpp"

namespace safetrack::drivers {

std::string_view to_string(SensorCondition c) {
  switch (c) {
    case SensorCondition::kOk:
      return "ok";
    case SensorCondition::kBlind:
      return "blind";
    case SensorCondition::kFaulted:
      return "faulted";
  }
  return "unknown condition";
}

std::string_view to_string(SensorFault f) {
  switch (f) {
    case SensorFault::kNone:
      return "none";
    case SensorFault::kConnectionRefused:
      return "connection refused";
    case SensorFault::kTimeout:
      return "timeout";
    case SensorFault::kConnectFailed:
      return "connect failed (host unreachable or not resolved)";
    case SensorFault::kConnectionLost:
      return "connection lost";
    case SensorFault::kLoginRejected:
      return "login rejected";
    case SensorFault::kCommandRejected:
      return "start-up command rejected";
    case SensorFault::kDeviceError:
      return "device error answer";
    case SensorFault::kDeviceStatus:
      return "device error status";
    case SensorFault::kContaminated:
      return "window contaminated";
    case SensorFault::kWrongIdentity:
      return "wrong device identity";
    case SensorFault::kProtocolError:
      return "protocol error (no valid telegram)";
    case SensorFault::kTooManyBeams:
      return "more beams than max_beams";
    case SensorFault::kBadDeviceParameters:
      return "unusable device parameters";
    case SensorFault::kConfigError:
      return "invalid driver configuration";
    case SensorFault::kNoData:
      return "no data";
    case SensorFault::kTooFewReturns:
      return "too few valid returns";
    case SensorFault::kNearFieldBlocked:
      return "near field blocked";
  }
  return "unknown fault";
}

}  // namespace safetrack::drivers
