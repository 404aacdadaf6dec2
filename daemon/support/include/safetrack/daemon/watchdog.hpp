#pragma once
// Liveness of the fusion loop, as seen by systemd's watchdog.
//
//   fusion thread                          supervisor (main thread)
//   -------------                          ------------------------
//   each cycle: heartbeat.beat(now)        every watchdog_interval():
//   (one atomic store, no I/O)               d = supervisor.tick(mono_now_ns())
//                                            if (d.ping) notifier.watchdog();
//                                            if (d.changed) log d's state
//
// WATCHDOG=1 means "the fusion loop is alive and deciding": it goes out while the last beat is at
// most `fusion.watchdog_stall_ms` old, whatever the loop decided; otherwise systemd's
// WatchdogSec= runs out and it restarts us. A stale, missing or blind sensor is not a reason to
// restart: the loop answers it with the fail-safe command (and a restart would only start over
// without data).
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
  /// @concurrent fusion thread only, once per decided cycle. No I/O, no allocation, no locks.
  void beat(MonoTimeNs now_ns) noexcept { last_beat_ns_.store(now_ns, std::memory_order_release); }

  /// @concurrent any thread. 0 = never beaten.
  MonoTimeNs last_beat_ns() const noexcept { return last_beat_ns_.load(std::memory_order_acquire); }

 private:
  static_assert(std::atomic<MonoTimeNs>::is_always_lock_free);
  std::atomic<MonoTimeNs> last_beat_ns_{0};
};

enum class FusionState {
  kNotStarted,  ///< no beat yet
  kFresh,       ///< beat recent enough: ping
  kStale,       ///< last beat older than the stall limit
};
std::string_view to_string(FusionState state);

struct WatchdogDecision {
  bool ping{false};  ///< send WATCHDOG=1 now
  FusionState state{FusionState::kNotStarted};
  std::int64_t heartbeat_age_ns{0};
  bool changed{false};  ///< state differs from the previous tick: log it
};

/// The pure rule: ping iff there was a beat and its age is <= stall_limit.
/// A beat "from the future" (impossible on one monotonic clock) counts as age 0.
WatchdogDecision decide_watchdog(MonoTimeNs last_beat_ns, MonoTimeNs now_ns,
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
