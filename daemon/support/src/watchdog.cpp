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
  }
  return "?";
}

WatchdogDecision decide_watchdog(MonoTimeNs last_beat_ns, MonoTimeNs now_ns,
                                 std::chrono::nanoseconds stall_limit) {
  WatchdogDecision d;
  if (last_beat_ns <= 0) {
    d.state = FusionState::kNotStarted;
    return d;
  }
  d.heartbeat_age_ns = now_ns > last_beat_ns ? now_ns - last_beat_ns : 0;
  if (d.heartbeat_age_ns > stall_limit.count()) {
    d.state = FusionState::kStale;
  } else {
    d.state = FusionState::kFresh;
    d.ping = true;
  }
  return d;
}

WatchdogDecision WatchdogSupervisor::tick(MonoTimeNs now_ns) {
  WatchdogDecision d = decide_watchdog(heartbeat_.last_beat_ns(), now_ns, stall_limit_);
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
  }
  return "?";
}

}  // namespace safetrack::daemon
