#include "safetrack/daemon/watchdog.hpp"

#include <fmt/format.h>

namespace safetrack::daemon {

std::string_view to_string(FusionState state) {
  switch (state) {
    case FusionState::kNotStarted:
      return "not started";
    case FusionState::kFresh:
      return "fresh";
    case FusionState::kStale:
      return "stale";
    case FusionState::kUnhealthy:
      return "unhealthy";
  }
  return "?";
}

WatchdogDecision decide_watchdog(MonoTimeNs last_beat_ns, bool healthy, MonoTimeNs now_ns,
                                 std::chrono::nanoseconds stall_limit) {
  WatchdogDecision d;
  if (last_beat_ns <= 0) {
    d.state = FusionState::kNotStarted;
    return d;
  }
  d.heartbeat_age_ns = now_ns > last_beat_ns ? now_ns - last_beat_ns : 0;
  if (d.heartbeat_age_ns > stall_limit.count()) {
    d.state = FusionState::kStale;
  } else if (!healthy) {
    d.state = FusionState::kUnhealthy;
  } else {
    d.state = FusionState::kFresh;
    d.ping = true;
  }
  return d;
}

WatchdogDecision WatchdogSupervisor::tick(MonoTimeNs now_ns) {
  // Read the beat first: a beat stored after it with a new healthy flag is only fresher.
  const MonoTimeNs last = heartbeat_.last_beat_ns();
  const bool healthy = heartbeat_.healthy();
  WatchdogDecision d = decide_watchdog(last, healthy, now_ns, stall_limit_);
  d.changed = d.state != state_;
  state_ = d.state;
  if (d.ping) {
    ++pings_;
  } else {
    ++withheld_;
  }
  return d;
}

std::string WatchdogSupervisor::describe(const WatchdogDecision& d) const {
  const double age_ms = static_cast<double>(d.heartbeat_age_ns) / 1e6;
  const double limit_ms = static_cast<double>(stall_limit_.count()) / 1e6;
  switch (d.state) {
    case FusionState::kNotStarted:
      return "fusion loop not started yet; withholding WATCHDOG=1";
    case FusionState::kFresh:
      return fmt::format("fusion loop fresh (last heartbeat {:.0f} ms ago); sending WATCHDOG=1",
                         age_ms);
    case FusionState::kStale:
      return fmt::format(
          "fusion loop stale: last heartbeat {:.0f} ms ago (limit {:.0f} ms); withholding "
          "WATCHDOG=1",
          age_ms, limit_ms);
    case FusionState::kUnhealthy:
      return fmt::format(
          "fusion loop reports unhealthy (last heartbeat {:.0f} ms ago); "
          "withholding WATCHDOG=1",
          age_ms);
  }
  return "?";
}

}  // namespace safetrack::daemon
