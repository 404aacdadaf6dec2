#pragma once
// Liveness of the fusion loop, as seen by systemd's watchdog.
//
//   fusion thread                          supervisor (main thread)
//   -------------                          ------------------------
//   each cycle: heartbeat.beat(now, ok)    every watchdog_interval():
//   (two atomic stores, no I/O)              d = supervisor.tick(mono_now_ns())
//                                            if (d.ping) notifier.watchdog();
//                                            if (d.changed) log d's state
//
// WATCHDOG=1 goes out only while the last beat is at most `fusion.watchdog_stall_ms` old and the
// loop reported itself healthy; otherwise systemd's WatchdogSec= runs out and it restarts us.
#include <atomic>
#include <chrono>
#include <cstdint>
#include <string>
#include <string_view>

#include "safetrack/core/types.hpp"

namespace safetrack::daemon {

/// What the fusion loop publishes about itself. Lock-free; one writer (the fusion thread).
class FusionHeartbeat {
 public:
  /// @concurrent fusion thread only. No I/O, no allocation, no locks.
  void beat(MonoTimeNs now_ns, bool healthy) noexcept {
    healthy_.store(healthy, std::memory_order_relaxed);
    last_beat_ns_.store(now_ns, std::memory_order_release);
  }
  /// @concurrent fusion thread only: reports unhealthy without beating.
  void set_healthy(bool healthy) noexcept { healthy_.store(healthy, std::memory_order_release); }

  /// @concurrent any thread. 0 = never beaten.
  MonoTimeNs last_beat_ns() const noexcept { return last_beat_ns_.load(std::memory_order_acquire); }
  /// @concurrent any thread.
  bool healthy() const noexcept { return healthy_.load(std::memory_order_acquire); }

 private:
  static_assert(std::atomic<MonoTimeNs>::is_always_lock_free);
  static_assert(std::atomic<bool>::is_always_lock_free);
  std::atomic<MonoTimeNs> last_beat_ns_{0};
  std::atomic<bool> healthy_{false};
};

enum class FusionState {
  kNotStarted,  ///< no beat yet
  kFresh,       ///< beat recent enough and healthy: ping
  kStale,       ///< last beat older than the stall limit
  kUnhealthy,   ///< beating, but the loop says it is unhealthy
};
std::string_view to_string(FusionState state);

struct WatchdogDecision {
  bool ping{false};  ///< send WATCHDOG=1 now
  FusionState state{FusionState::kNotStarted};
  std::int64_t heartbeat_age_ns{0};
  bool changed{false};  ///< state differs from the previous tick: log it
};

/// The pure rule: ping iff there was a beat, its age is <= stall_limit and the loop is healthy.
/// A beat "from the future" (impossible on one monotonic clock) counts as age 0.
WatchdogDecision decide_watchdog(MonoTimeNs last_beat_ns, bool healthy, MonoTimeNs now_ns,
                                 std::chrono::nanoseconds stall_limit);

/// Decides each tick whether to send WATCHDOG=1, and notices state changes for the log.
class WatchdogSupervisor {
 public:
  WatchdogSupervisor(const FusionHeartbeat& heartbeat, std::chrono::nanoseconds stall_limit)
      : heartbeat_(heartbeat), stall_limit_(stall_limit) {}

  WatchdogDecision tick(MonoTimeNs now_ns);

  FusionState state() const { return state_; }
  std::uint64_t pings() const { return pings_; }
  std::uint64_t withheld() const { return withheld_; }
  std::chrono::nanoseconds stall_limit() const { return stall_limit_; }

  /// One line for the log, e.g. "fusion loop stale: last heartbeat 612 ms ago (limit 500 ms);
  /// withholding WATCHDOG=1".
  std::string describe(const WatchdogDecision& d) const;

 private:
  const FusionHeartbeat& heartbeat_;
  std::chrono::nanoseconds stall_limit_;
  FusionState state_{FusionState::kNotStarted};
  std::uint64_t pings_{0};
  std::uint64_t withheld_{0};
};

}  // namespace safetrack::daemon
