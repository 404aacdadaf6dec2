#pragma once
// Configuration of the CAN safety link (block `can:` of the daemon config; docs/CAN.md).
#include <cstdint>
#include <string>

#include "safetrack/core/param_archive.hpp"

namespace safetrack::ipc::can {

struct CanParams {
  bool enabled{false};
  std::string interface { "can0" };
  std::uint32_t safety_can_id{0x0A0};
  std::uint32_t safety_data_id{0x5354};
  bool status_enabled{true};
  std::uint32_t status_can_id{0x0A1};
  std::uint32_t status_data_id{0x5355};
  std::uint32_t period_ms{20};
  std::uint32_t max_command_age_ms{100};
  std::uint32_t sndbuf_bytes{0};
  std::uint32_t busoff_retry_ms{1000};

  template <typename Archive>
  void serialize(Archive& a) {
    a("enabled", enabled, kAny,
      "send the cyclic safety frame on CAN; the safety controller must then be configured to "
      "time out on it (docs/CAN.md)");
    a("interface", interface, kAny,
      "SocketCAN interface name (e.g. can0); must exist and be up at start-up");
    a("safety_can_id", safety_can_id, Bounds{0, 0x7FF},
      "11-bit CAN id of the safety frame (docs/CAN.md); low ids win arbitration");
    a("safety_data_id", safety_data_id, Bounds{0, 0xFFFF},
      "16-bit data id the safety frame's CRC covers; the receiver must use the same");
    a("status_enabled", status_enabled, kAny, "also send the diagnostic status frame each cycle");
    a("status_can_id", status_can_id, Bounds{0, 0x7FF}, "11-bit CAN id of the status frame");
    a("status_data_id", status_data_id, Bounds{0, 0xFFFF},
      "16-bit data id the status frame's CRC covers");
    a("period_ms", period_ms, Bounds{1, 1000},
      "send period of the cyclic frames [ms]; receiver timeout recommendation: 3 periods");
    a("max_command_age_ms", max_command_age_ms, Bounds{1, 10000},
      "stop sending when the latest command is older than this (de-energise to trip); must "
      "exceed the fusion period plus its jitter [ms]");
    a("sndbuf_bytes", sndbuf_bytes, Bounds{0, 1048576},
      "SO_SNDBUF of the CAN socket; 0 = the kernel's minimum, so no stale frames can queue "
      "[bytes]");
    a("busoff_retry_ms", busoff_retry_ms, Bounds{1, 600000},
      "while bus-off nothing is sent; sending resumes on CAN_ERR_RESTARTED, or when a carrier "
      "check (SIOCGIFFLAGS IFF_RUNNING), made every this long, finds the controller running "
      "again [ms]");
  }
};

}  // namespace safetrack::ipc::can
