#pragma once
// Real-time set-up of the daemon's threads. Without privileges (CAP_SYS_NICE, CAP_IPC_LOCK, or
// LimitRTPRIO/LimitMEMLOCK) these calls fail: every failure is returned as a warning to log,
// the daemon keeps running with what it got, nothing throws.
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "safetrack/core/types.hpp"
#include "safetrack/daemon/config.hpp"

namespace safetrack::daemon {

/// CLOCK_MONOTONIC now, in ns: the clock of every stamp in safetrack.
MonoTimeNs mono_now_ns() noexcept;

/// Applies `config` to the calling thread: its name (cut to 15 characters), its scheduling
/// policy and priority (pthread_setschedparam) and its CPU affinity (pthread_setaffinity_np).
/// @return one warning per setting that could not be applied; empty = all applied.
std::vector<std::string> apply_thread_policy(const ThreadConfig& config,
                                             std::string_view thread_name);

/// Default for lock_memory(): what a loop thread's stack may reach.
inline constexpr std::size_t kDefaultPrefaultStackBytes = 256 * 1024;

/// mlockall(MCL_CURRENT | MCL_FUTURE), then touches `prefault_stack_bytes` of the calling
/// thread's stack so its pages are resident before the loop starts.
/// @note With MCL_FUTURE every later mapping, thread stacks included (8 MiB each by default),
///       is locked and populated when it is mapped: give threads small stacks.
/// @return a warning when memory could not be locked (the daemon then runs unlocked). Sanitizer
///         builds never lock (their shadow memory is terabytes) and always warn.
std::optional<std::string> lock_memory(
    std::size_t prefault_stack_bytes = kDefaultPrefaultStackBytes);

/// Touches `bytes` of the calling thread's stack (call at the start of each real-time thread).
void prefault_stack(std::size_t bytes = kDefaultPrefaultStackBytes);

/// Sleeps until the absolute CLOCK_MONOTONIC time `deadline_ns` (returns at once when it has
/// passed; an interrupting signal does not cut the sleep short).
void sleep_until_ns(MonoTimeNs deadline_ns);

/// A periodic schedule on absolute CLOCK_MONOTONIC deadlines (clock_nanosleep TIMER_ABSTIME),
/// so that the loop's own run time does not shift later cycles. Deadlines are always
/// start + k * period; a cycle that overran skips the deadlines it missed.
///
///   start      d1         d2         d3         d4
///   |----------|----------|----------|----------|
///              ^ wait_next() returns 0 at d1; the cycle then runs long, until x:
///              ==========================x
///                                        ^ wait_next() returns at once with 1: d2 is
///                                          served late (now), d3 is skipped, next is d4
///
/// Invariant: (next_deadline_ns() - start) / period == 1 + wakeups() + overruns().
class PeriodicTimer {
 public:
  explicit PeriodicTimer(std::chrono::nanoseconds period, MonoTimeNs start_ns = mono_now_ns());

  /// Sleeps until the next deadline (returns at once when it has passed).
  /// @return how many deadlines were skipped: 0 when woken before the following deadline.
  std::uint64_t wait_next();

  MonoTimeNs start_ns() const { return start_ns_; }
  MonoTimeNs next_deadline_ns() const { return next_ns_; }
  std::int64_t period_ns() const { return period_ns_; }
  std::uint64_t wakeups() const { return wakeups_; }
  std::uint64_t overruns() const { return overruns_; }

 private:
  std::int64_t period_ns_;
  MonoTimeNs start_ns_;
  MonoTimeNs next_ns_;
  std::uint64_t wakeups_{0};
  std::uint64_t overruns_{0};
};

}  // namespace safetrack::daemon
