#pragma once
// HokuyoDriver: a SensorDriver for Ethernet Hokuyo scanners (UST-10LX/20LX, UTM-30LX-EW) over
// SCIP 2.0 on TCP. Everything happens inside acquire(), which never blocks: each call advances a
// state machine by what the socket has now, reads a bounded number of bytes, and hands the
// oldest undelivered complete scan, preprocessed, to the caller: one scan per call. Replies after
// it stay framed (has_buffered_scan()); the socket is read again only once none is left.
//
//   kBackoff --(time)--> kConnecting --> kStopping (QT) --> kVersion (VV) --> kParameters (PP)
//      ^                                                                          |
//      |        kStreaming <-- kStartStream (MD/ME) <-- kLaserOn (BM) <-- kState (II)
//      |            |                                   ^
//      |            |        (optional) kTimeAdjust: TM0, TM1 x n, TM2 --+
//      +--- fault --+  any step: timeout, error status, malformed reply, drop, stall
//
// Faults are named (HokuyoFault) and counted by kind; after one the socket is closed and a new
// connection is tried after a bounded exponential backoff. The destructor sends QT (best effort,
// non-blocking). See docs/drivers/hokuyo.md.
#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>

#include "safetrack/core/expected.hpp"
#include "safetrack/core/param_archive.hpp"
#include "safetrack/core/types.hpp"
#include "safetrack/drivers/device_clock.hpp"
#include "safetrack/drivers/hokuyo/scan_conversion.hpp"
#include "safetrack/drivers/hokuyo/scip.hpp"
#include "safetrack/drivers/hokuyo/scip_reply.hpp"
#include "safetrack/drivers/lidar_scan.hpp"
#include "safetrack/drivers/plausibility.hpp"
#include "safetrack/drivers/sensor_driver.hpp"

namespace safetrack::drivers::hokuyo {

struct HokuyoParams {
  std::string host{"192.168.0.10"};  ///< numeric IPv4 address (no DNS in the sensor thread)
  int port{kDefaultPort};
  bool intensities{false};  ///< stream ME (range + intensity) instead of MD
  int cluster{1};           ///< adjacent steps merged into one value (the device keeps the min)
  int skip{0};              ///< scans skipped between two sent scans (rate / (skip + 1))
  double connect_timeout_s{1.0};  ///< TCP connect must finish within this [s]
  double reply_timeout_s{1.0};    ///< each start-up command must be answered within this [s]
  /// Streaming: no valid scan for this long = stall = reconnect [s]; at least 4 scan periods
  /// are allowed whatever the value.
  double stall_timeout_s{0.2};
  double backoff_initial_s{0.1};  ///< first reconnect delay after a fault [s]
  double backoff_max_s{5.0};      ///< the delay doubles per failed attempt up to this [s]
  bool time_adjust{true};         ///< TM0/TM1/TM2 at connect to measure the clock offset
  int time_adjust_samples{10};    ///< TM1 requests per connect
  /// Without a usable TM seed: latency from the end of the sweep to reception (processing and
  /// transfer), added to the sweep time to place the first beam [s].
  double latency_floor_s{0.0};
  int max_read_bytes{65536};  ///< bytes read per acquire() at most
  /// VV VEND must contain this (a device of another maker on the port is refused).
  std::string expected_vendor{"Hokuyo"};
  /// PP MODL must start with this (e.g. UTM-30LX); empty = any model.
  std::string expected_model;
  LidarPreprocessParams preprocess;
  PlausibilityParams plausibility;
  DeviceClockParams clock;  ///< tick rate and wrap are the driver's (1 ms, 24 bit)

  /// Largest batch (UTM/UST: 1081 steps / cluster), to size the ring slots.
  std::size_t max_points_per_batch() const;

  template <typename Archive>
  void serialize(Archive& a) {
    a("host", host, kAny, "IPv4 address of the scanner (numeric, e.g. 192.168.0.10)");
    a("port", port, Bounds{1, 65535}, "TCP port of SCIP 2.0 (10940 on every Ethernet Hokuyo)");
    a("intensities", intensities, kAny, "stream ME (range + intensity) instead of MD (range)");
    a("cluster", cluster, Bounds{1, 99},
      "adjacent steps merged into one value by the device (it reports their minimum)");
    a("skip", skip, Bounds{0, 9}, "scans skipped between two sent scans: rate / (skip + 1)");
    a("connect_timeout_s", connect_timeout_s, Bounds{0.0, 60.0, Bounds::kOpenMin},
      "TCP connect must complete within this [s]");
    a("reply_timeout_s", reply_timeout_s, Bounds{0.0, 60.0, Bounds::kOpenMin},
      "each start-up command (QT, VV, PP, II, TM, BM, MD) must be answered within this [s]");
    a("stall_timeout_s", stall_timeout_s, Bounds{0.0, 60.0, Bounds::kOpenMin},
      "while streaming, no valid scan for this long (at least 4 scan periods) = stall, "
      "reconnect [s]");
    a("backoff_initial_s", backoff_initial_s, Bounds{0.0, 60.0},
      "delay before the first reconnect after a fault [s]");
    a("backoff_max_s", backoff_max_s, Bounds{0.0, 600.0},
      "the reconnect delay doubles per failed attempt up to this [s]");
    a("time_adjust", time_adjust, kAny,
      "measure the device clock offset with TM0/TM1/TM2 at connect (recommended)");
    a("time_adjust_samples", time_adjust_samples, Bounds{1, 50}, "TM1 requests per connect");
    a("latency_floor_s", latency_floor_s, Bounds{0.0, 1.0},
      "without a TM seed: processing + transfer latency after the sweep [s]");
    a("max_read_bytes", max_read_bytes, Bounds{1024, 1048576},
      "bytes read from the socket per acquire() at most [bytes]");
    a("expected_vendor", expected_vendor, kAny,
      "VV VEND must contain this, or the device is refused as wrong identity; empty = any");
    a("expected_model", expected_model, kAny,
      "PP MODL must start with this (e.g. UTM-30LX, UST-10LX), or the device is refused as "
      "wrong identity; empty = any model");
    a.nested("preprocess", preprocess);
    a.nested("plausibility", plausibility);
    a.nested("clock", clock);
  }
};

enum class HokuyoConfigError : std::uint8_t {
  kBadHost,  ///< not a numeric IPv4 address
  kBadPort,
  kBadCluster,  ///< outside 1..99
  kBadSkip,     ///< outside 0..9
  kBadTimeout,  ///< a timeout or backoff that is not positive / max below initial
  kBadReadLimit,
};
std::string_view to_string(HokuyoConfigError e);
Status<HokuyoConfigError> validate(const HokuyoParams& params);

/// Why the driver dropped (or could not make) a connection. Each kind has its own counter.
enum class HokuyoFault : std::uint8_t {
  kNone,
  kConfigError,     ///< invalid HokuyoParams: the driver never connects
  kConnectRefused,  ///< host reachable, nothing listening (wrong port, sensor booting)
  kConnectTimeout,  ///< no answer to the TCP connect (wrong address, cable, firewall)
  kConnectFailed,   ///< any other connect error (network unreachable, ...)
  kPeerClosed,      ///< the device closed the connection
  kReadError,       ///< recv failed (connection reset)
  kWriteError,      ///< send failed
  kReplyTimeout,    ///< a start-up command was not answered in time ("connected, no data")
  kMalformedReply,  ///< a start-up reply failed to parse (see malformed_replies)
  kBadParameters,   ///< PP unusable (missing or inconsistent geometry)
  kDeviceError,     ///< an error status (see last_device_status())
  kStreamStall,     ///< streaming, but no valid scan within the stall timeout
  kWrongIdentity,   ///< VV vendor or PP model is not the configured one
};
inline constexpr std::size_t kHokuyoFaultKinds = 14;
std::string_view to_string(HokuyoFault f);

enum class HokuyoState : std::uint8_t {
  kConfigError,
  kBackoff,
  kConnecting,
  kStopping,         ///< QT sent (resets a device left streaming)
  kVersion,          ///< VV sent
  kParameters,       ///< PP sent
  kState,            ///< II sent
  kTimeAdjustEnter,  ///< TM0 sent
  kTimeAdjustRead,   ///< TM1 sent
  kTimeAdjustLeave,  ///< TM2 sent
  kLaserOn,          ///< BM sent
  kStartStream,      ///< MD/ME sent, waiting for its 00 answer
  kStreaming,
};
std::string_view to_string(HokuyoState s);

struct HokuyoCounters {
  std::uint64_t connect_attempts{0};
  std::uint64_t connections{0};         ///< TCP connects that succeeded
  std::uint64_t streams_started{0};     ///< handshakes completed (MD/ME accepted)
  std::uint64_t scans{0};               ///< valid scans received
  std::uint64_t scans_superseded{0};    ///< valid scans replaced before delivery (0 in streaming)
  std::uint64_t replies{0};             ///< complete replies framed
  std::uint64_t malformed_replies{0};   ///< replies that failed to parse, skipped
  std::uint64_t checksum_errors{0};     ///< of which: a line's checksum was wrong
  std::uint64_t unexpected_replies{0};  ///< valid replies to another command (e.g. late scans)
  std::uint64_t framer_overflows{0};    ///< replies longer than the reply buffer, dropped
  std::uint64_t device_errors{0};       ///< replies with an error status
  std::uint64_t clock_warps{0};         ///< device clock jumps detected (stamp fell back to host)
  std::uint64_t bytes_received{0};
  std::array<std::uint64_t, kHokuyoFaultKinds> faults{};  ///< indexed by HokuyoFault

  std::uint64_t fault_count(HokuyoFault f) const { return faults[static_cast<std::size_t>(f)]; }
};

/// What the driver knows about the newest scan it delivered.
struct HokuyoScanInfo {
  std::uint32_t device_stamp_ms{0};  ///< the scan's 24-bit device stamp
  MonoTimeNs stamp_ns{0};            ///< host time of the first beam (the batch stamp)
  MonoTimeNs received_ns{0};         ///< host time the scan was received (kernel stamp)
  ClockState clock_state{ClockState::kNoSync};
  bool clock_seeded{false};       ///< the latency floor came from a TM seed
  std::uint32_t values{0};        ///< values in the scan
  ConversionCounters conversion;  ///< error codes and beyond-DMAX values in that scan
  PreprocessCounters preprocess;  ///< what preprocessing removed from that scan
};

class HokuyoDriver final : public SensorDriver {
 public:
  /// No I/O here: the first acquire() starts connecting. Invalid params (see validate()) put
  /// the driver in kConfigError: every acquire() then returns kFault.
  /// @note Allocates its buffers here; acquire() does not allocate.
  HokuyoDriver(const HokuyoParams& params, const SensorMount& mount);
  /// Sends QT (best effort, non-blocking) and closes the connection.
  ~HokuyoDriver() override;
  HokuyoDriver(const HokuyoDriver&) = delete;
  HokuyoDriver& operator=(const HokuyoDriver&) = delete;

  SensorKind kind() const override { return SensorKind::kLidar2D; }
  /// Never blocks. @return kBatch with the newest complete scan's points (base frame, stamped
  /// with the host time of its first beam); kNoData; kFault on the call that detected a fault
  /// (no batch then; the driver reconnects by itself).
  AcquireResult acquire(MonoTimeNs now_ns, std::span<ObstaclePoint> out) override;
  DriverCounters counters() const override;
  int wait_fd() const override;
  bool has_buffered_scan() const override;

  const HokuyoCounters& hokuyo_counters() const;
  HokuyoState state() const;
  HokuyoFault last_fault() const;
  /// The state the driver was in when the last fault happened.
  HokuyoState last_fault_state() const;
  /// The last error status a device sent, with the command it answered.
  DeviceStatus last_device_status() const;
  /// The cause reported with the last acquire().
  SensorFault sensor_fault() const;
  std::string_view last_device_status_command() const;
  /// PP / VV / II of the current connection; valid once the handshake got that far.
  const SensorParameters& sensor_parameters() const;
  const VersionInfo& version() const;
  const SensorState& sensor_state() const;
  const HokuyoScanInfo& last_scan() const;
  ClockStatus clock_status() const;
  /// The TM seed's uncertainty of this connection [ns]; 0 when none was used.
  MonoTimeNs clock_seed_width_ns() const;
  /// The latency floor in use (first beam to earliest reception) [ns].
  MonoTimeNs clock_latency_ns() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace safetrack::drivers::hokuyo
