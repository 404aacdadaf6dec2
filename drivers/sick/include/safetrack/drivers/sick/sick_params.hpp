#pragma once
// The configuration of one SICK lidar (SickParams) and its two enums, apart from the driver so a
// config loader can include it without sockets or codec declarations. Every field is visited by
// serialize(Archive&) (core/param_archive.hpp); the daemon's YAML archives load, validate, echo
// and document it (see docs/drivers/sick.md, "Configuration").
#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <utility>

#include "safetrack/core/param_archive.hpp"
#include "safetrack/drivers/device_clock.hpp"
#include "safetrack/drivers/lidar_scan.hpp"
#include "safetrack/drivers/plausibility.hpp"

namespace safetrack::drivers::sick {

/// Device family: selects the angle convention (scan_convert.hpp).
enum class SickFamily : std::uint8_t { kTim, kLms1xx, kLms5xx, kCustom };
constexpr auto enum_names(SickFamily /*unused*/) {
  using P = std::pair<SickFamily, std::string_view>;
  return std::array{P{SickFamily::kTim, "tim"}, P{SickFamily::kLms1xx, "lms1xx"},
                    P{SickFamily::kLms5xx, "lms5xx"}, P{SickFamily::kCustom, "custom"}};
}

enum class SickProtocol : std::uint8_t { kColaB, kColaA };
constexpr auto enum_names(SickProtocol /*unused*/) {
  using P = std::pair<SickProtocol, std::string_view>;
  return std::array{P{SickProtocol::kColaB, "cola_b"}, P{SickProtocol::kColaA, "cola_a"}};
}

struct SickParams {
  std::string host{"192.168.0.1"};  ///< IPv4 address or name (resolved once, at construction)
  int port{2112};
  SickProtocol protocol{SickProtocol::kColaB};
  SickFamily family{SickFamily::kTim};
  double custom_zero_offset_deg{-90.0};  ///< family custom: sensor angle of device 0 deg [deg]
  bool custom_clockwise{false};          ///< family custom: device angles grow clockwise
  int echo{1};                           ///< which DIST channel (1..5) to use
  bool query_output_range{true};         ///< read LMPoutputRange during the start-up
  double connect_timeout_s{2.0};
  double answer_timeout_s{1.0};         ///< per start-up step [s]
  double first_scan_timeout_s{3.0};     ///< subscription to first scan [s]
  double scan_timeout_s{0.5};           ///< no scan for this long while streaming = stall [s]
  double reconnect_min_s{0.1};          ///< first backoff after a fault [s]
  double reconnect_max_s{5.0};          ///< backoff doubles up to this [s]
  int max_beams{2000};                  ///< sizes the scan buffers (LMS5xx: 1141)
  int max_read_bytes_per_call{262144};  ///< bound of one acquire() call's reading [bytes]
  int max_bad_telegrams{10};            ///< this many bad telegrams in a row = reconnect
  /// DeviceIdent's name must start with this; empty = the family's (TiM, LMS1, LMS5; custom:
  /// any name, but the device must answer DeviceIdent).
  std::string identity_prefix;
  DeviceClockParams clock;  ///< tick rate/wrap fixed: u32 microseconds
  LidarPreprocessParams preprocess;
  PlausibilityParams plausibility;

  /// Largest number of points one batch carries (sizes the ring slots).
  std::size_t max_points_per_batch() const { return static_cast<std::size_t>(max_beams); }

  template <typename Archive>
  void serialize(Archive& a) {
    a("host", host, kAny, "device IPv4 address or host name (resolved once at start-up)");
    a("port", port, Bounds{1, 65535}, "TCP port: 2112 (CoLa-B, most TiM) or 2111 (CoLa-A)");
    a("protocol", protocol, kAny, "cola_b (binary) or cola_a (ASCII)");
    a("family", family, kAny,
      "device family, selects the angle convention: tim, lms1xx, lms5xx (90 deg device = "
      "forward, counter-clockwise) or custom");
    a("custom_zero_offset_deg", custom_zero_offset_deg, Bounds{-360.0, 360.0},
      "family custom: sensor-frame angle of the device's 0 deg [deg]");
    a("custom_clockwise", custom_clockwise, kAny,
      "family custom: the device's angles grow clockwise seen from above");
    a("echo", echo, Bounds{1, 5}, "which echo's distance channel (DIST1..DIST5) is used");
    a("query_output_range", query_output_range, kAny,
      "read LMPoutputRange during the start-up (logged geometry check)");
    a("connect_timeout_s", connect_timeout_s, Bounds{0.01, 60.0}, "TCP connect deadline [s]");
    a("answer_timeout_s", answer_timeout_s, Bounds{0.01, 60.0},
      "deadline of each start-up answer [s]");
    a("first_scan_timeout_s", first_scan_timeout_s, Bounds{0.01, 120.0},
      "deadline from the subscription to the first scan [s]");
    a("scan_timeout_s", scan_timeout_s, Bounds{0.01, 60.0},
      "no scan for this long while streaming is a stall: counted, then reconnect [s]");
    a("reconnect_min_s", reconnect_min_s, Bounds{0.0, 60.0}, "first reconnect backoff [s]");
    a("reconnect_max_s", reconnect_max_s, Bounds{0.0, 600.0},
      "the backoff doubles after each failed attempt up to this [s]");
    a("max_beams", max_beams, Bounds{1, 20000}, "beams per scan the buffers hold");
    a("max_read_bytes_per_call", max_read_bytes_per_call, Bounds{1024, 16777216},
      "bytes read at most in one sensor period [bytes]");
    a("max_bad_telegrams", max_bad_telegrams, Bounds{1, 100000},
      "this many malformed telegrams in a row make the driver reconnect");
    a("identity_prefix", identity_prefix, kAny,
      "the name the device gives in sRN DeviceIdent must start with this, or it is refused as "
      "wrong identity; empty = the family's (tim: TiM, lms1xx: LMS1, lms5xx: LMS5, custom: any)");
    a.nested("clock", clock);
    a.nested("preprocess", preprocess);
    a.nested("plausibility", plausibility);
  }
};

}  // namespace safetrack::drivers::sick
