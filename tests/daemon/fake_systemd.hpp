#pragma once
// Plays systemd's side of the sd_notify(3) protocol for tests: an AF_UNIX datagram socket in a
// fresh temporary directory, whose path goes into NOTIFY_SOCKET, and a collector of what arrives.
//
//   safetrack::testing::FakeSystemd systemd;
//   systemd.export_env();                         // this process: setenv NOTIFY_SOCKET
//   // or, for a child: env = systemd.child_env(std::chrono::seconds(2)) (adds WATCHDOG_USEC)
//   ...
//   auto ready = systemd.wait_for("READY=1", std::chrono::seconds(5));
//   ASSERT_TRUE(ready);
//
// Every wait is bounded by its timeout; nothing blocks forever.
#include <sys/types.h>

#include <chrono>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace safetrack::testing {

/// One datagram as received.
struct NotifyMessage {
  std::string text;             ///< e.g. "READY=1\nSTATUS=running"
  std::int64_t received_ns{0};  ///< CLOCK_MONOTONIC when it was read
  pid_t sender_pid{0};          ///< from SCM_CREDENTIALS; 0 when not available

  /// Whether one line of the message is exactly `assignment` (e.g. "WATCHDOG=1").
  bool has(std::string_view assignment) const;
  /// The value of `VAR=` in the message, e.g. value("STATUS").
  std::optional<std::string> value(std::string_view var) const;
};

class FakeSystemd {
 public:
  /// Creates the socket. Throws std::runtime_error when it cannot (a broken test machine).
  FakeSystemd();
  ~FakeSystemd();
  FakeSystemd(const FakeSystemd&) = delete;
  FakeSystemd& operator=(const FakeSystemd&) = delete;

  /// The socket path for NOTIFY_SOCKET.
  const std::string& socket_path() const { return socket_path_; }

  /// Sets NOTIFY_SOCKET in this process's environment (and WATCHDOG_USEC/WATCHDOG_PID for this
  /// process when `watchdog` is given). unset_env() removes them again.
  void export_env(std::optional<std::chrono::microseconds> watchdog = std::nullopt) const;
  static void unset_env();

  /// "NAME=value" entries for a child process (execve-style): NOTIFY_SOCKET and, when given,
  /// WATCHDOG_USEC (without WATCHDOG_PID, so that any pid accepts it).
  std::vector<std::string> child_env(
      std::optional<std::chrono::microseconds> watchdog = std::nullopt) const;

  /// Reads what has arrived, waiting up to `timeout` for the first datagram. Returns the new
  /// messages (also appended to messages()).
  std::vector<NotifyMessage> poll(std::chrono::milliseconds timeout);

  /// Waits up to `timeout` for the next message containing `assignment`. wait_for() reads the
  /// received messages in order, like a stream: each call starts after the message the previous
  /// call returned (or gave up at), so two calls for "WATCHDOG=1" find two different pings.
  std::optional<NotifyMessage> wait_for(std::string_view assignment,
                                        std::chrono::milliseconds timeout);

  /// Every message received so far, in order.
  const std::vector<NotifyMessage>& messages() const { return messages_; }
  /// How many received messages contain `assignment`.
  std::size_t count(std::string_view assignment) const;
  /// Forgets the received messages (not the socket).
  void clear() {
    messages_.clear();
    consumed_ = 0;
  }

 private:
  std::string dir_;
  std::string socket_path_;
  int fd_{-1};
  std::vector<NotifyMessage> messages_;
  std::size_t consumed_{0};  ///< messages already returned by wait_for
};

}  // namespace safetrack::testing
