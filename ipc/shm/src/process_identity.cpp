#include "safetrack/ipc/detail/process_identity.hpp"

#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cstdio>
#include <cstring>
#include <string_view>

namespace safetrack::ipc::detail {
namespace {

// Fields of /proc/<pid>/stat after the ")" that closes the command name (which may itself hold
// spaces and parentheses, hence the search for the last ')'): field 3 is the state, field 22 the
// start time.
constexpr int kStateField = 3;
constexpr int kStartTimeField = 22;

}  // namespace

std::optional<ProcStat> read_proc_stat(pid_t pid) {
  if (pid <= 0) {
    return std::nullopt;
  }
  char path[32];
  std::snprintf(path, sizeof(path), "/proc/%d/stat", static_cast<int>(pid));
  const int fd = ::open(path, O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    return std::nullopt;
  }
  char buffer[1024];
  std::size_t used = 0;
  while (used < sizeof(buffer)) {
    const ssize_t got = ::read(fd, buffer + used, sizeof(buffer) - used);
    if (got < 0 && errno == EINTR) {
      continue;
    }
    if (got <= 0) {
      break;
    }
    used += static_cast<std::size_t>(got);
  }
  ::close(fd);
  const std::string_view text(buffer, used);
  const std::size_t close_paren = text.rfind(')');
  if (close_paren == std::string_view::npos) {
    return std::nullopt;
  }
  ProcStat stat;
  int field = kStateField;
  std::size_t pos = close_paren + 1;
  while (pos < text.size() && field <= kStartTimeField) {
    while (pos < text.size() && text[pos] == ' ') {
      ++pos;
    }
    const std::size_t end = std::min(text.find(' ', pos), text.size());
    const std::string_view token = text.substr(pos, end - pos);
    if (field == kStateField && !token.empty()) {
      stat.state = token.front();
    } else if (field == kStartTimeField) {
      const auto [ptr, ec] =
          std::from_chars(token.data(), token.data() + token.size(), stat.start_time);
      if (ec != std::errc{} || ptr != token.data() + token.size()) {
        return std::nullopt;
      }
      return stat;
    }
    ++field;
    pos = end;
  }
  return std::nullopt;
}

ProcessIdentity self_identity() {
  ProcessIdentity self;
  self.pid = ::getpid();
  if (const auto stat = read_proc_stat(self.pid)) {
    self.start_time = stat->start_time;
  }
  return self;
}

Liveness probe_process(pid_t pid, std::uint64_t start_time, std::uint64_t start_mask) {
  if (pid <= 0) {
    return Liveness::kDead;
  }
  // Signal 0 checks existence only. EPERM means it exists but belongs to another user.
  if (::kill(pid, 0) != 0 && errno == ESRCH) {
    return Liveness::kDead;
  }
  const auto stat = read_proc_stat(pid);
  if (!stat) {
    // Exists for kill() but /proc says nothing (it may have just exited, or /proc is mounted with
    // hidepid): ask kill() once more and otherwise assume the owner lives.
    return (::kill(pid, 0) != 0 && errno == ESRCH) ? Liveness::kDead : Liveness::kAlive;
  }
  if (stat->state == 'Z' || stat->state == 'X') {
    return Liveness::kDead;  // exited, not yet reaped: it will never touch the segment again
  }
  if (start_time != 0 && stat->start_time != 0 &&
      (stat->start_time & start_mask) != (start_time & start_mask)) {
    return Liveness::kReused;
  }
  return Liveness::kAlive;
}

}  // namespace safetrack::ipc::detail
