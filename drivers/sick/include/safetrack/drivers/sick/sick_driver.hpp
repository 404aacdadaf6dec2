#pragma once
// SickDriver: a SICK TiM/LMS lidar on TCP (CoLa-B or CoLa-A) as a SensorDriver.
//
// State machine (each waiting state has a deadline; any fault closes the socket and retries after
// a bounded exponential backoff):
//
//   kIdle --connect(non-blocking)--> kConnecting --writable--> kLogin   (sMN SetAccessMode 03 ..)
//     ^                                                          | sAN SetAccessMode 01
//     |                                                   kIdentify (sRN DeviceIdent)
//     |                                                          | sRA DeviceIdent <family name>
//     |                                                 kQueryRange (sRN LMPoutputRange; optional)
//     |  fault: drop, timeout, sFA, garbage, stall               | sRA LMPoutputRange
//     +------- backoff (min..max, doubling) <-----  kStartMeasurement (sMN LMCstartmeas) -> sAN 00
//                                                        kRun (sMN Run) -> sAN Run 01
//                                                        kSubscribe (sEN LMDscandata 1) -> sEA 01
//                                                        kStreaming: sSN LMDscandata ...
//
// acquire() never blocks: it polls the connect, sends the few-byte requests (MSG_DONTWAIT) and
// reads at most max_read_bytes_per_call. It parses complete telegrams in order (each scan feeds
// the clock estimator and the plausibility monitor) up to the first scan, converts that one and
// preprocesses it into the slot: one scan per call, the oldest undelivered. Telegrams after it
// stay in the framer (has_buffered_scan()) and the socket is read again only once the framer
// holds no complete telegram, so no scan is dropped. Every result carries the sensor's
// condition and its cause (SensorFault).
#include <netinet/in.h>

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "safetrack/core/param_archive.hpp"
#include "safetrack/drivers/device_clock.hpp"
#include "safetrack/drivers/lidar_scan.hpp"
#include "safetrack/drivers/plausibility.hpp"
#include "safetrack/drivers/sensor_driver.hpp"
#include "safetrack/drivers/sick/cola.hpp"
#include "safetrack/drivers/sick/scan_convert.hpp"
#include "safetrack/drivers/sick/scan_data.hpp"
#include "safetrack/drivers/sick/sick_params.hpp"

namespace safetrack::drivers::sick {

constexpr Encoding encoding_of(SickProtocol p) {
  return p == SickProtocol::kColaA ? Encoding::kColaA : Encoding::kColaB;
}

enum class SickState : std::uint8_t {
  kIdle,        ///< not connected; waiting for the backoff to expire
  kConnecting,  ///< non-blocking connect in progress
  kLogin,
  kIdentify,  ///< sRN DeviceIdent sent: is it the configured kind of device?
  kQueryRange,
  kStartMeasurement,
  kRun,
  kSubscribe,
  kStreaming,
};
std::string_view to_string(SickState s);

/// Why the driver last dropped its connection (or could not get one). Each start-up failure has
/// its own name, so "connected but no data" is told apart from "port closed" or "wrong protocol".
enum class SickFault : std::uint8_t {
  kNone,
  kResolveFailed,   ///< host name did not resolve
  kSocketFailed,    ///< socket() failed
  kConnectRefused,  ///< host reachable, port closed (or in use by another client)
  kConnectTimeout,  ///< no answer to the TCP connect within connect_timeout_s
  kHostUnreachable,
  kConnectFailed,  ///< another connect error (sys_errno says which)
  kSendFailed,
  kConnectionClosed,  ///< the device closed the connection
  kSocketError,       ///< recv error (sys_errno)
  kAnswerTimeout,     ///< connected, a start-up answer missing (state says which step)
  kProtocolMismatch,  ///< connected, bytes arrive but no telegram of the configured protocol
  kLoginRejected,     ///< sAN SetAccessMode 00
  kCommandRejected,   ///< LMCstartmeas / Run / subscription answered with failure
  kDeviceError,       ///< sFA <code> (device_error says which)
  kNoScans,           ///< subscribed, but no scan within first_scan_timeout_s
  kStall,             ///< scans stopped for scan_timeout_s
  kGarbage,           ///< max_bad_telegrams malformed telegrams in a row
  kDeviceStatus,      ///< a scan reported a device error status
  kWrongIdentity,     ///< DeviceIdent names another device than the family (or identity_prefix)
  kTooManyBeams,      ///< a scan has more beams than max_beams: reconfigure, not malformed
};
std::string_view to_string(SickFault f);

struct SickFaultInfo {
  SickFault fault{SickFault::kNone};
  SickState state{SickState::kIdle};                ///< the step it happened in
  DeviceError device_error;                         ///< for kDeviceError
  std::array<std::uint8_t, 2> device_status{0, 0};  ///< for kDeviceStatus
  int sys_errno{0};
  MonoTimeNs at_ns{0};
};

struct SickCounters {
  std::uint64_t connect_attempts{0};
  std::uint64_t connects{0};    ///< TCP connections established
  std::uint64_t reconnects{0};  ///< connect attempts after the first
  std::uint64_t sessions{0};    ///< start-ups that reached streaming
  std::uint64_t faults{0};      ///< every SickFault event
  std::uint64_t connect_failures{0};
  std::uint64_t timeouts{0};       ///< connect and start-up answer timeouts
  std::uint64_t stalls{0};         ///< kStall and kNoScans
  std::uint64_t disconnects{0};    ///< closed by the device or socket errors
  std::uint64_t device_errors{0};  ///< sFA answers
  std::uint64_t rejected{0};       ///< answers saying "failed" (login, start, run, subscribe)
  std::uint64_t device_status_errors{0};
  std::uint64_t contamination_warnings{0};
  std::uint64_t contamination_errors{0};  ///< scans delivered, but the sensor is blind
  std::uint64_t laser_off_scans{0};       ///< device status "1 0": kept (see DeviceStatusInfo)
  std::uint64_t too_many_beams{0};        ///< scans with more beams than max_beams
  std::uint64_t wrong_identity{0};
  std::uint64_t malformed{0};  ///< telegrams that did not parse or convert
  std::uint64_t bad_checksums{0};
  std::uint64_t oversize{0};
  std::uint64_t garbage_bytes{0};
  std::uint64_t unexpected_telegrams{0};
  std::uint64_t scans{0};    ///< scan telegrams decoded
  std::uint64_t batches{0};  ///< scans preprocessed into a slot
  /// Superseded by a newer scan before delivery (0: one scan per acquire(), the rest stays
  /// buffered; kept for a driver queue that would overflow).
  std::uint64_t dropped_scans{0};
  std::uint64_t scan_counter_gaps{0};  ///< the device's scan counter skipped
  std::uint64_t clock_resets{0};       ///< device clock warps detected
  std::uint64_t truncated{0};
  std::uint64_t bytes_received{0};
};

/// The newest scan delivered.
struct SickScanInfo {
  std::uint16_t scan_counter{0};
  std::uint16_t telegram_counter{0};
  std::uint32_t time_since_power_on_us{0};
  std::uint32_t time_of_transmission_us{0};
  MonoTimeNs host_receive_ns{0};
  MonoTimeNs stamp_ns{0};  ///< estimated host time of beam 0
  ClockState clock_state{ClockState::kNoSync};
  double clock_latency_s{0.0};
  std::uint32_t beams{0};
  PreprocessCounters preprocess;
};

class SickDriver final : public SensorDriver {
 public:
  /// Resolves `params.host` (may block on DNS: call at configure time). Nothing connects yet:
  /// the first acquire() starts the connection.
  /// @note Allocates its buffers here; acquire() does not allocate.
  SickDriver(const SickParams& params, const SensorMount& mount);
  ~SickDriver() override;
  SickDriver(const SickDriver&) = delete;
  SickDriver& operator=(const SickDriver&) = delete;

  SensorKind kind() const override { return SensorKind::kLidar2D; }
  /// @param now_ns CLOCK_MONOTONIC now (deadlines); receive stamps are taken from the socket.
  /// @return kBatch with the oldest undelivered scan; kNoData when none is new (also on a stall,
  ///   counted);
  ///   kFault when the connection failed or the device reported an error in this call.
  AcquireResult acquire(MonoTimeNs now_ns, std::span<ObstaclePoint> out) override;
  DriverCounters counters() const override;
  int wait_fd() const override { return state_ == SickState::kConnecting ? -1 : fd_; }
  bool has_buffered_scan() const override { return framer_may_hold_; }

  SickCounters sick_counters() const;
  SickState state() const { return state_; }
  const SickFaultInfo& last_fault() const { return last_fault_; }
  const SickScanInfo& last_scan() const { return last_scan_; }
  ClockStatus clock_status() const { return clock_.status(); }
  /// The LMPoutputRange answer of the current/last session, if queried.
  const std::optional<OutputRangeAnswer>& output_range() const { return output_range_; }
  const SickParams& params() const { return params_; }
  /// The name DeviceIdent gave in the current/last session (empty before).
  std::string_view device_name() const { return {device_name_.data(), device_name_size_}; }
  /// The name prefix a device must answer DeviceIdent with (identity_prefix or the family's).
  std::string_view expected_identity() const;
  /// The condition reported with the last acquire().
  SensorFault sensor_fault() const { return reported_fault_; }

 private:
  void start_connect(MonoTimeNs now);
  void finish_connect(MonoTimeNs now);
  void enter(SickState s, MonoTimeNs now);
  bool send_request(SickState s, MonoTimeNs now);
  void read_available(MonoTimeNs now);
  /// Handles the framer's complete telegrams up to the first scan. @return a scan is pending.
  bool take_buffered(MonoTimeNs now);
  void handle_payload(std::span<const std::byte> payload, MonoTimeNs rx_ns, MonoTimeNs now);
  void handle_scan(const Telegram& t, MonoTimeNs rx_ns, MonoTimeNs now);
  void bad_telegram(MonoTimeNs now);
  void check_stream_damage(MonoTimeNs now);
  void check_deadlines(MonoTimeNs now);
  void fault(SickFault f, MonoTimeNs now, int sys_errno = 0);
  void check_identity(const Telegram& t, MonoTimeNs now);
  void close_socket();

  SickParams params_;
  Encoding enc_;
  AngleConvention convention_;
  LidarPreprocessor preprocessor_;
  PlausibilityMonitor plausibility_;
  Framer framer_;
  DeviceClockEstimator clock_;

  bool address_ok_{false};
  sockaddr_in address_{};
  int fd_{-1};
  SickState state_{SickState::kIdle};
  MonoTimeNs deadline_ns_{0};  ///< of the current waiting state
  MonoTimeNs next_attempt_ns_{0};
  double backoff_s_{0.0};
  bool session_has_scan_{false};
  MonoTimeNs last_scan_ns_{0};
  std::uint64_t garbage_at_connect_{0};
  std::uint64_t telegrams_at_connect_{0};
  std::uint64_t framer_dropped_seen_{0};  ///< framer bad checksums + oversize already counted
  std::uint64_t telegrams_seen_{0};
  std::uint64_t garbage_seen_{0};  ///< garbage bytes at the last complete telegram
  int bad_run_{0};
  bool fault_this_call_{false};
  bool fault_in_call_{false};  ///< any fault in this call, stalls included
  bool have_scan_counter_{false};
  std::uint16_t last_scan_counter_{0};

  std::vector<std::uint16_t> raw_;
  std::vector<float> ranges_;
  std::vector<float> intensities_;
  std::optional<LidarScan> pending_;  ///< the converted scan this call delivers
  MonoTimeNs framer_rx_ns_{0};        ///< receive stamp of the read that filled the framer last
  bool framer_may_hold_{false};       ///< complete telegrams may follow the delivered scan
  std::array<std::byte, 64> request_{};

  SickCounters counters_;
  SickFaultInfo last_fault_;
  SickScanInfo last_scan_;
  std::optional<OutputRangeAnswer> output_range_;
  std::array<char, 64> device_name_{};
  std::size_t device_name_size_{0};
  // The condition reported with each result: the last fault until a scan clears it.
  SensorFault reported_fault_{SensorFault::kNone};
  std::uint32_t reported_detail_{0};
  bool scan_contaminated_{false};  ///< the newest scan's contamination error bit
};

}  // namespace safetrack::drivers::sick
