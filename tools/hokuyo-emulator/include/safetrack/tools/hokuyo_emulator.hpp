#pragma once
// An emulated Hokuyo scanner speaking SCIP 2.0 on TCP, for tests and demos without hardware
// (docs/drivers/hokuyo.md, "Emulator"). It models a UTM-30LX-EW or a UST-10LX: answers VV, PP,
// II, BM, QT, RS, RT, TM0/1/2, MD/MS/ME and GD/GS/GE, and streams scans at the model's rate,
// ray-cast from the simulator's world (drivers/sim). Its 24-bit millisecond clock can start
// anywhere (e.g. just before the wrap) and drift; faults can be injected. It knows the true host
// time of every scan's first beam, so that tests can measure the driver's time stamps.
//
// One client at a time (like the devices): a new connection replaces the old one.
// The event loop runs on the thread that calls run(), or on its own thread with start().
#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "safetrack/core/expected.hpp"
#include "safetrack/core/types.hpp"
#include "safetrack/drivers/sim/sim_lidar.hpp"

namespace safetrack::tools::hokuyo {

enum class EmulatedModel : std::uint8_t { kUtm30lxEw, kUst10lx };

/// What PP reports for a model, and how the emulator names it.
struct ModelSpec {
  std::string_view name;     ///< MODL, e.g. "UTM-30LX-EW"
  std::string_view product;  ///< VV PROD
  std::uint32_t dmin_mm, dmax_mm, ares, amin, amax, afrt, scan_rpm;
};
const ModelSpec& model_spec(EmulatedModel m);
/// "utm-30lx-ew" or "ust-10lx".
std::optional<EmulatedModel> model_from_name(std::string_view name);

struct EmulatorOptions {
  EmulatedModel model{EmulatedModel::kUtm30lxEw};
  std::string bind_address{"127.0.0.1"};
  std::uint16_t port{10940};  ///< 0 = an ephemeral port (see port())
  std::string scenario{"walk_around"};
  sim::LidarMount mount{};  ///< the scanner's pose on the simulated robot
  std::uint64_t seed{1};
  double range_noise_m{0.01};
  double clock_start_ms{0.0};         ///< device clock at start (may be fractional; wraps at 2^24)
  double clock_drift_ppm{0.0};        ///< device clock (and motor) rate error vs host
  double processing_delay_s{0.0003};  ///< from the sweep's last step to sending the scan
  // --- faults
  bool split_writes{false};        ///< replies go out in small pieces, 1 ms apart
  int corrupt_every{0};            ///< every Nth scan gets a bad data checksum; 0 = never
  double disconnect_after_s{0.0};  ///< drop the client once, this long after start; 0 = never
  double stall_after_s{0.0};       ///< go silent this long after start; 0 = never
  double stall_for_s{0.0};         ///< ... for this long; 0 = for ever
  std::string status_error;        ///< 2-char code to answer `status_error_command` with
  std::string status_error_command{"BM"};
  std::string scan_status;  ///< 2-char status streamed instead of 99 (e.g. 50: hardware fault)
  bool blinded{false};      ///< every step without an echo (covered or dazzled)
  bool near_field_blocked{false};  ///< every step returns at 40 mm (something on the window)
  std::string vendor;              ///< VV VEND; empty = "Hokuyo Automatic Co.,Ltd."
  std::string model_name;          ///< PP/II MODL; empty = the model's
  double duration_s{0.0};          ///< run() returns after this long; 0 = until stop()
  // Step mode (HokuyoEmulator::set_obstacle): a person-sized cylinder of this diameter whose near
  // side is this far straight ahead (step afrt), in every scan produced while it is switched on.
  double step_obstacle_distance_m{0.6};
  double step_obstacle_diameter_m{0.4};
};

/// One streamed scan as it left the emulator (step mode, HokuyoEmulator::sent_since).
struct HokuyoSentScan {
  std::uint64_t sequence{0};  ///< 0, 1, 2, ... over the emulator's life
  std::uint32_t stamp_ms{0};  ///< the scan's device time stamp
  bool obstacle{false};       ///< the step obstacle was in this scan
  MonoTimeNs first_beam_ns{0};
  /// Host CLOCK_MONOTONIC just after the send() that wrote the scan's last byte returned; 0 while
  /// part of it is still queued.
  MonoTimeNs last_byte_ns{0};
};

struct EmulatorStats {
  std::uint64_t connections{0};
  std::uint64_t commands{0};
  std::uint64_t quits{0};  ///< QT commands received
  std::uint64_t scans_sent{0};
  /// Scans whose last byte the kernel accepted (send() returned it); scans_sent minus this is
  /// what was still queued in the emulator when it stopped or the client went away.
  std::uint64_t scans_written{0};
  std::uint64_t scans_corrupted{0};
  std::uint64_t disconnects{0};  ///< injected
  std::uint64_t write_chunks{0};
  bool stalled{false};
};

class HokuyoEmulator {
 public:
  /// Binds and listens (the port is known when this returns). Errors name the cause.
  static Expected<std::unique_ptr<HokuyoEmulator>, std::string> create(
      const EmulatorOptions& options);
  ~HokuyoEmulator();  ///< stops and joins the thread of start(), closes sockets
  HokuyoEmulator(const HokuyoEmulator&) = delete;
  HokuyoEmulator& operator=(const HokuyoEmulator&) = delete;

  std::uint16_t port() const { return port_; }
  const EmulatorOptions& options() const { return options_; }

  /// The event loop, on the calling thread, until request_stop() or duration_s.
  void run();
  /// run() on a thread of its own.
  void start();
  /// Asks the loop to return within a few ms. Async-signal-safe.
  void request_stop() { stop_.store(true, std::memory_order_relaxed); }
  /// request_stop() and join the thread of start().
  void stop();

  /// @concurrent may be called from any thread.
  EmulatorStats stats() const;
  /// The true host time of the first beam of the scan stamped `stamp_ms` (the last few
  /// thousand scans). @concurrent may be called from any thread.
  std::optional<MonoTimeNs> true_first_beam_ns(std::uint32_t stamp_ms) const;
  /// The device clock at host time `host_ns` [ms, unwrapped]. @concurrent
  double device_ms(MonoTimeNs host_ns) const;

  /// Step mode: the obstacle is in every scan produced after this call. @concurrent
  void set_obstacle(bool present);
  bool obstacle() const;
  /// The streamed scans with sequence >= `sequence` (of the last 100000), oldest first.
  /// @concurrent
  std::vector<HokuyoSentScan> sent_since(std::uint64_t sequence) const;
  /// The sequence number the next streamed scan will get. @concurrent
  std::uint64_t next_sequence() const;

 private:
  struct Loop;
  explicit HokuyoEmulator(const EmulatorOptions& options);

  EmulatorOptions options_;
  std::uint16_t port_{0};
  int listen_fd_{-1};
  MonoTimeNs epoch_ns_{0};
  std::atomic<bool> stop_{false};
  std::thread thread_;
  std::unique_ptr<Loop> loop_;
  mutable std::mutex mutex_;  ///< guards stats_ and the truth ring inside loop_
  EmulatorStats stats_;
};

}  // namespace safetrack::tools::hokuyo
