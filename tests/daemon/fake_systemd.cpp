#include "fake_systemd.hpp"

#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <stdexcept>

namespace safetrack::testing {
namespace {

std::int64_t now_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

[[noreturn]] void fail(const std::string& what) {
  throw std::runtime_error("FakeSystemd: " + what + ": " + std::strerror(errno));
}

}  // namespace

bool NotifyMessage::has(std::string_view assignment) const {
  std::string_view rest = text;
  while (!rest.empty()) {
    const auto nl = rest.find('\n');
    const std::string_view line = rest.substr(0, nl);
    if (line == assignment) return true;
    if (nl == std::string_view::npos) break;
    rest.remove_prefix(nl + 1);
  }
  return false;
}

std::optional<std::string> NotifyMessage::value(std::string_view var) const {
  std::string_view rest = text;
  while (!rest.empty()) {
    const auto nl = rest.find('\n');
    const std::string_view line = rest.substr(0, nl);
    if (line.size() > var.size() && line.substr(0, var.size()) == var && line[var.size()] == '=') {
      return std::string(line.substr(var.size() + 1));
    }
    if (nl == std::string_view::npos) break;
    rest.remove_prefix(nl + 1);
  }
  return std::nullopt;
}

FakeSystemd::FakeSystemd() {
  char templ[] = "/tmp/safetrack-fake-systemd-XXXXXX";
  if (mkdtemp(templ) == nullptr) fail("mkdtemp");
  dir_ = templ;
  socket_path_ = dir_ + "/notify";

  fd_ = socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
  if (fd_ < 0) fail("socket");
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  if (socket_path_.size() >= sizeof(addr.sun_path)) fail("socket path too long");
  std::memcpy(addr.sun_path, socket_path_.c_str(), socket_path_.size() + 1);
  if (bind(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) != 0) fail("bind");
  // Like systemd: ask for the sender's credentials (NotifyAccess=main checks the pid).
  const int one = 1;
  if (setsockopt(fd_, SOL_SOCKET, SO_PASSCRED, &one, sizeof(one)) != 0) fail("SO_PASSCRED");
}

FakeSystemd::~FakeSystemd() {
  if (fd_ >= 0) close(fd_);
  std::error_code ec;
  std::filesystem::remove_all(dir_, ec);
}

void FakeSystemd::export_env(std::optional<std::chrono::microseconds> watchdog) const {
  setenv("NOTIFY_SOCKET", socket_path_.c_str(), 1);
  if (watchdog) {
    setenv("WATCHDOG_USEC", std::to_string(watchdog->count()).c_str(), 1);
    setenv("WATCHDOG_PID", std::to_string(getpid()).c_str(), 1);
  } else {
    unsetenv("WATCHDOG_USEC");
    unsetenv("WATCHDOG_PID");
  }
}

void FakeSystemd::unset_env() {
  unsetenv("NOTIFY_SOCKET");
  unsetenv("WATCHDOG_USEC");
  unsetenv("WATCHDOG_PID");
}

std::vector<std::string> FakeSystemd::child_env(
    std::optional<std::chrono::microseconds> watchdog) const {
  std::vector<std::string> env{"NOTIFY_SOCKET=" + socket_path_};
  if (watchdog) env.push_back("WATCHDOG_USEC=" + std::to_string(watchdog->count()));
  return env;
}

std::vector<NotifyMessage> FakeSystemd::poll(std::chrono::milliseconds timeout) {
  std::vector<NotifyMessage> fresh;
  pollfd pfd{fd_, POLLIN, 0};
  int wait_ms = static_cast<int>(timeout.count());
  while (true) {
    const int r = ::poll(&pfd, 1, wait_ms);
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) break;
    // Drain everything queued, then look again without waiting.
    while (true) {
      char buf[4096];
      alignas(cmsghdr) char control[CMSG_SPACE(sizeof(ucred))];
      iovec iov{buf, sizeof(buf)};
      msghdr msg{};
      msg.msg_iov = &iov;
      msg.msg_iovlen = 1;
      msg.msg_control = control;
      msg.msg_controllen = sizeof(control);
      const ssize_t n = recvmsg(fd_, &msg, MSG_DONTWAIT);
      if (n < 0) break;  // EAGAIN: drained
      NotifyMessage m;
      m.text.assign(buf, static_cast<std::size_t>(n));
      m.received_ns = now_ns();
      for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c != nullptr; c = CMSG_NXTHDR(&msg, c)) {
        if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SCM_CREDENTIALS) {
          ucred cred{};
          std::memcpy(&cred, CMSG_DATA(c), sizeof(cred));
          m.sender_pid = cred.pid;
        }
      }
      fresh.push_back(m);
      messages_.push_back(std::move(m));
    }
    wait_ms = 0;
  }
  return fresh;
}

std::optional<NotifyMessage> FakeSystemd::wait_for(std::string_view assignment,
                                                   std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (true) {
    for (; consumed_ < messages_.size(); ++consumed_) {
      if (messages_[consumed_].has(assignment)) return messages_[consumed_++];
    }
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) return std::nullopt;
    poll(std::min(left, std::chrono::milliseconds(50)));
  }
}

std::size_t FakeSystemd::count(std::string_view assignment) const {
  std::size_t n = 0;
  for (const NotifyMessage& m : messages_) n += m.has(assignment) ? 1 : 0;
  return n;
}

}  // namespace safetrack::testing
