#include "safetrack/daemon/notify.hpp"

#include <systemd/sd-daemon.h>

#include <cstdint>
#include <cstdlib>

namespace safetrack::daemon {
namespace {

std::string one_line(std::string_view text) {
  std::string out(text);
  for (char& ch : out) {
    if (ch == '\n' || ch == '\r') ch = ' ';
  }
  return out;
}

std::string with_status(std::string_view assignment, std::string_view status) {
  std::string out(assignment);
  if (!status.empty()) out += "\nSTATUS=" + one_line(status);
  return out;
}

}  // namespace

bool Notifier::enabled() {
  const char* socket = std::getenv("NOTIFY_SOCKET");
  return socket != nullptr && socket[0] != '\0';
}

NotifyResult Notifier::send(const std::string& assignments) const {
  // unset_environment = 0: keep NOTIFY_SOCKET, later calls need it.
  const int r = sd_notify(0, assignments.c_str());
  if (r < 0) return Unexpected{std::error_code(-r, std::generic_category())};
  return r > 0;
}

NotifyResult Notifier::ready(std::string_view status) const {
  return send(with_status("READY=1", status));
}

NotifyResult Notifier::watchdog() const {
  return send("WATCHDOG=1");
}

NotifyResult Notifier::stopping(std::string_view status) const {
  return send(with_status("STOPPING=1", status));
}

NotifyResult Notifier::status(std::string_view text) const {
  return send("STATUS=" + one_line(text));
}

NotifyResult Notifier::extend_timeout(std::chrono::microseconds extra) const {
  return send("EXTEND_TIMEOUT_USEC=" + std::to_string(extra.count()));
}

std::optional<std::chrono::microseconds> watchdog_interval() {
  std::uint64_t usec = 0;
  if (sd_watchdog_enabled(0, &usec) <= 0 || usec == 0) return std::nullopt;
  return std::chrono::microseconds(static_cast<std::int64_t>(usec / 2));
}

}  // namespace safetrack::daemon
