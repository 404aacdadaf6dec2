#pragma once
// A SICK TiM/LMS device on 127.0.0.1 for tests and demos: answers the CoLa start-up sequence like
// a real device (CoLa-B or CoLa-A) and streams LMDscandata ray-cast from the simulator's world,
// with fault injection. The core is this library so a test can run it on a thread; the program
// safetrack-sick-emulator (main.cpp) is a thin command line around it.
//
// Device clock: time since power-on [us] = clock_start_us + elapsed * (1 + clock_drift_ppm 1e-6),
// wrapping at 2^32 like the device's u32. Each scan's beam 0 is measured at a known host
// monotonic time, recorded in truth() so tests can measure the driver's stamp error.
#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <span>
#include <string>
#include <vector>

#include "safetrack/core/expected.hpp"
#include "safetrack/core/types.hpp"
#include "safetrack/drivers/lidar_scan.hpp"
#include "safetrack/drivers/sick/cola.hpp"

namespace safetrack::tools {

enum class EmulatedModel : std::uint8_t {
  kTim,     ///< DIST1 + RSSI1 (16 bit)
  kLms1xx,  ///< DIST1 (16 bit) + RSSI1 (8 bit)
  kLms5xx,  ///< DIST1 + DIST2 + RSSI1 (16 bit)
};

/// A cylinder of `diameter_m` whose centre walks, in the device frame, from (x0_m, y0_m) to
/// (x1_m, y1_m) and back at speed_mps (a triangle wave: at the start at origin_ns), evaluated at
/// the host CLOCK_MONOTONIC time at which a scan's beam 0 is measured (the time the driver's stamp
/// estimates): every process on the host can compute the truth at any stamp with
/// moving_target_position().
struct MovingTarget {
  bool enabled{false};
  double x0_m{2.0};
  double y0_m{-1.5};
  double x1_m{2.0};
  double y1_m{1.5};
  double speed_mps{1.0};
  double diameter_m{0.4};
  MonoTimeNs origin_ns{0};  ///< at (x0_m, y0_m), walking towards (x1_m, y1_m)
};

/// The target's centre (device frame x, y) at host monotonic `t_ns`.
std::array<double, 2> moving_target_position(const MovingTarget& target, MonoTimeNs t_ns);

struct SickEmulatorOptions {
  std::uint16_t port{0};  ///< 0 = ephemeral
  drivers::sick::Encoding encoding{drivers::sick::Encoding::kColaB};
  std::string scenario{"walk_around"};
  drivers::SensorMount mount{0.3, 0.0, 0.2, 0.0};
  int beams{811};
  double fov_deg{270.0};
  double rate_hz{15.0};
  EmulatedModel model{EmulatedModel::kTim};
  float scale_factor{1.0F};  ///< DIST raw = mm / scale_factor
  double max_range_m{20.0};
  double range_noise_m{0.01};
  std::uint64_t seed{1};
  std::string device_name;  ///< non-empty: the scans carry a name block (may contain spaces)
  /// The name sRN DeviceIdent answers with; empty = the model's (TiM5xx, LMS1xxxx, LMS5xx).
  std::string ident;
  std::uint32_t clock_start_us{3'000'000'000U};
  double clock_drift_ppm{0.0};
  double latency_jitter_s{0.0};  ///< each scan is sent late by U(0, this) [s]

  // Faults
  bool split_writes{false};        ///< every telegram is written in three pieces
  int corrupt_every{0};            ///< every Nth scan is corrupted (checksum/token + garbage)
  double disconnect_after_s{0.0};  ///< drop the first streaming client after this long
  int disconnect_count{1};         ///< ... and this many sessions in all, each after that long
  double stall_after_s{0.0};       ///< the first streaming session goes silent after this long
  bool wrong_answers{false};       ///< answer the login with sFA (access denied)
  bool reject_login{false};        ///< answer the login with sAN SetAccessMode 00
  bool blinded{false};             ///< every beam without an echo (covered or dazzled)
  bool near_field_blocked{false};  ///< every beam returns at 30 mm (something on the window)
  /// The device status bytes of every scan (0 0 = ok; 0 1 error, 0 4 contamination error).
  std::array<std::uint8_t, 2> device_status{0, 0};
  double duration_s{0.0};  ///< 0 = until stopped

  /// Set: the ranges of each scan come from here instead of the ray-cast world (safetrack-replay
  /// serves a recording's scans): called once per scan with the time of its beam 0 since the
  /// emulator was created [s] and room for `beams` ranges [m]; returns how many it wrote.
  std::function<std::size_t(double t_s, std::span<float> ranges)> range_source;

  // Step mode: an obstacle that appears and vanishes at instants the caller controls
  // (SickEmulator::set_obstacle): a person-sized cylinder (diameter step_obstacle_diameter_m)
  // whose near side is step_obstacle_distance_m straight ahead of the device, added to the
  // ray-cast world. Whether a scan shows it is decided when the scan's sweep starts.
  double step_obstacle_distance_m{0.6};
  double step_obstacle_diameter_m{0.4};

  // Moving-target mode (tests of measurement time): a person-sized cylinder that walks to and fro
  // at a known speed, added to the ray-cast world. See moving_target_position().
  MovingTarget moving_target;
};

struct SickEmulatorStats {
  std::uint64_t connections{0};
  std::uint64_t requests{0};
  std::uint64_t scans_sent{0};
  /// Scans whose last byte the kernel accepted (send() returned it); scans_sent minus this is
  /// what was still queued in the emulator when it stopped or the client went away.
  std::uint64_t scans_written{0};
  std::uint64_t corrupted{0};
  std::uint64_t disconnects_injected{0};
  std::uint64_t stalls_injected{0};
  std::uint64_t error_answers{0};
};

/// Ground truth of one sent scan.
struct SickTruth {
  std::uint16_t scan_counter{0};
  std::uint32_t time_since_power_on_us{0};
  MonoTimeNs first_beam_ns{0};  ///< host monotonic time beam 0 was "measured"
  bool corrupted{false};
};

/// One streamed telegram as it left the emulator (step mode, SickEmulator::sent_since).
struct SickSentTelegram {
  std::uint64_t sequence{0};  ///< 0, 1, 2, ... over the emulator's life
  std::uint16_t scan_counter{0};
  bool obstacle{false};         ///< the step obstacle was in this scan
  MonoTimeNs first_beam_ns{0};  ///< host monotonic time beam 0 was "measured"
  /// Host CLOCK_MONOTONIC just after the write() that sent the telegram's last byte returned;
  /// 0 while part of it is still queued.
  MonoTimeNs last_byte_ns{0};
};

class SickEmulator {
 public:
  /// Binds and listens on 127.0.0.1:port. @return an error text if that fails.
  static Expected<std::unique_ptr<SickEmulator>, std::string> create(
      const SickEmulatorOptions& options);
  ~SickEmulator();
  SickEmulator(const SickEmulator&) = delete;
  SickEmulator& operator=(const SickEmulator&) = delete;

  std::uint16_t port() const { return port_; }
  /// Serves clients one at a time until `stop` is set, stop() is called or duration_s elapses.
  void run(const std::atomic<bool>& stop);
  void stop() { stop_.store(true); }

  SickEmulatorStats stats() const;
  std::vector<SickTruth> truth() const;  ///< the last 100000 scans sent

  /// Step mode: the obstacle is in every scan whose sweep starts after this call (thread-safe).
  void set_obstacle(bool present);
  bool obstacle() const;
  /// The streamed telegrams with sequence >= `sequence` (of the last 100000), oldest first; a
  /// telegram whose last byte is still queued has last_byte_ns 0 and is returned again later.
  std::vector<SickSentTelegram> sent_since(std::uint64_t sequence) const;
  /// The sequence number the next streamed telegram will get.
  std::uint64_t next_sequence() const;

 private:
  struct Impl;
  explicit SickEmulator(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
  std::uint16_t port_{0};
  std::atomic<bool> stop_{false};
};

}  // namespace safetrack::tools
