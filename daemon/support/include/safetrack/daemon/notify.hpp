#pragma once
// systemd service notification (sd_notify(3)) for a Type=notify unit: READY=1 once the pipeline
// runs, WATCHDOG=1 while the fusion loop is healthy (see watchdog.hpp), STOPPING=1 on shutdown.
// Outside systemd (no NOTIFY_SOCKET) every call is a no-op that reports "not sent".
#include <chrono>
#include <optional>
#include <string>
#include <string_view>
#include <system_error>

#include "safetrack/core/expected.hpp"

namespace safetrack::daemon {

/// Result of one notification: true = sent, false = not running under systemd (no
/// NOTIFY_SOCKET), error = the socket exists but sending failed.
using NotifyResult = Expected<bool, std::error_code>;

/// Sends state changes to the service manager. Thread-compatible (call from one thread, the
/// supervisor); never call from the fusion thread, which does no I/O.
class Notifier {
 public:
  /// Whether NOTIFY_SOCKET is set, i.e. the service manager listens.
  static bool enabled();

  /// READY=1, with STATUS=`status` in the same message when not empty.
  NotifyResult ready(std::string_view status = {}) const;
  /// WATCHDOG=1: "still alive". Only send when the fusion loop is fresh and healthy.
  NotifyResult watchdog() const;
  /// STOPPING=1, with an optional STATUS.
  NotifyResult stopping(std::string_view status = {}) const;
  /// STATUS=`text` (free text shown by systemctl status; newlines become spaces).
  NotifyResult status(std::string_view text) const;
  /// EXTEND_TIMEOUT_USEC: asks for more start-up (or stop) time, e.g. while sensors connect.
  NotifyResult extend_timeout(std::chrono::microseconds extra) const;

  /// Any assignment list, e.g. "RELOADING=1". Prefer the named calls.
  NotifyResult send(const std::string& assignments) const;
};

/// How often to send WATCHDOG=1: half of WATCHDOG_USEC when the unit has WatchdogSec= (and
/// WATCHDOG_PID, if set, is this process), else nothing.
std::optional<std::chrono::microseconds> watchdog_interval();

}  // namespace safetrack::daemon
