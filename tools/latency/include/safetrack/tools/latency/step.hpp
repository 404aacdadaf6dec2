#pragma once
// safetrack-latency step: the step test. An emulated SICK lidar (in this process) shows an
// obstacle 0.6 m ahead at random instants; the time from the last byte of the first telegram
// that shows it to the first PROTECTIVE_STOP this process takes over DDS is one step's latency.
#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

#include "safetrack/tools/latency/stats.hpp"

namespace safetrack::tools::latency {

struct StepOptions {
  int steps{1000};
  bool spawn{true};         ///< start safetrackd; false: attach to a running one (--no-spawn)
  std::string daemon_path;  ///< empty: next to this program in the build tree, or on PATH
  std::string robot_id{"latency_step"};
  int domain{-1};                  ///< -1: one of this process's own (spawn), 0 (no spawn)
  std::uint16_t port{0};           ///< emulator port, 0 = ephemeral (no spawn: the daemon's config)
  std::string lidar{"sick"};       ///< "sick" (TiM, CoLa-B) or "hokuyo" (UTM-30LX-EW, 40 Hz)
  double rate_hz{15.0};            ///< the emulated TiM's scan rate
  double hold_s{0.2};              ///< the obstacle stays this long after the first STOP
  double miss_timeout_s{2.0};      ///< no STOP this long after t0: a missed step
  double release_timeout_s{10.0};  ///< no RUN this long after the obstacle vanished: abort
  double startup_timeout_s{30.0};
  double release_hold_s{0.05};  ///< the generated config's safety.decision.release_hold_s
  /// The generated config's safety.decision.reaction_time_s; 0 = the daemon's default (0.1 s).
  /// Main's polling pipeline (before issue 12) needed 0.2 s: its data was often too old, and the
  /// latency_exceeded STOPs hid the obstacle's.
  double reaction_time_s{0.0};
  /// SocketCAN interface (e.g. vcan0): the generated config enables safety.can on it and the
  /// tool reads the safety frames there too (latency to the first STOP frame). Empty: off.
  std::string can_interface;
  bool cpu_hog{false};  ///< a busy process pinned to the last CPU
  bool rt{false};       ///< SCHED_FIFO + affinity for the daemon's sensor and fusion threads
  std::uint64_t seed{1};
  std::string json_path;
  std::string svg_path;
  std::string csv_path;
  std::string work_dir;  ///< config and daemon log; empty: a new directory under /tmp
  bool keep_work_dir{false};
  bool progress{true};
};

/// One step.
struct StepRecord {
  int index{0};
  std::int64_t set_ns{0};         ///< the obstacle was switched on
  std::int64_t t0_ns{0};          ///< last byte of the first telegram showing it (0: none)
  std::uint32_t scan_counter{0};  ///< that telegram's scan counter
  std::int64_t stop_taken_ns{0};  ///< the first PROTECTIVE_STOP after t0 was taken (0: missed)
  bool missed{false};
  int fail_open{0};  ///< RUN/SLOW commands taken between the first STOP and removal
  int commands_during_hold{0};
  int other_stops{0};  ///< STOPs after t0 for another reason than the obstacle (e.g. latency)
  std::int64_t can_stop_ns{0};   ///< the first STOP safety frame after t0 was read (0: none)
  int can_fail_open{0};          ///< RUN/SLOW frames after that, before removal
  std::int64_t removed_ns{0};    ///< the obstacle was switched off
  std::int64_t run_taken_ns{0};  ///< the first RUN decided after that was taken (0: none yet)
  std::string reason;            ///< the STOP's reason
  Stamps stamps;                 ///< the STOP's LatencyStamps, taken_ns = stop_taken_ns
  std::int64_t latency_ns() const { return stop_taken_ns - t0_ns; }
};

/// Exit codes of run_step: 0 all steps seen, never fail-open; 1 a missed step or a fail-open
/// event; 2 setup error (daemon did not start, never RUN, DDS, files); 77 --rt without root.
/// `steps_out`, when given, receives every step's record.
int run_step(const StepOptions& options, const std::atomic<bool>& stop,
             std::vector<StepRecord>* steps_out = nullptr);

/// The emulated lidar's scan rate [Hz].
double lidar_rate_hz(const StepOptions& options);

/// The daemon config the step test generates (exposed for tests and --print-config).
std::string step_config(const StepOptions& options, int domain, std::uint16_t port, int cpus);

}  // namespace safetrack::tools::latency
