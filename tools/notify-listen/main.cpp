// safetrack-notify-listen: plays systemd's side of the sd_notify(3) protocol for one command, so
// READY and the watchdog can be watched without systemd (a robot computer's shell, a container).
//
//   safetrack-notify-listen --watchdog-ms 2000 --duration-s 15 -- safetrackd --config my.yaml
//
// Prints every notification with its time since start, then the number of WATCHDOG=1 pings and
// the longest gap between them (and from READY to the first ping). The gap systemd would act on
// is WatchdogSec: a gap above --watchdog-ms is flagged. Exits with the command's exit status.
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

namespace {

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

std::string one_line(std::string text) {
  std::replace(text.begin(), text.end(), '\n', ' ');
  return text;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "Runs a command with NOTIFY_SOCKET set and prints what it notifies (READY, WATCHDOG)"};
  int watchdog_ms = 2000;
  double duration_s = 0.0;
  std::vector<std::string> command;
  app.add_option("--watchdog-ms", watchdog_ms,
                 "WATCHDOG_USEC given to the command, in ms (0: none)")
      ->check(CLI::Range(0, 3'600'000));
  app.add_option("--duration-s", duration_s,
                 "send SIGTERM to the command after this long (0: never)")
      ->check(CLI::Range(0.0, 86400.0));
  app.add_option("command", command, "the command and its arguments (after --)")->required();
  CLI11_PARSE(app, argc, argv);

  char dir_template[] = "/tmp/safetrack-notify-XXXXXX";
  if (mkdtemp(dir_template) == nullptr) {
    std::perror("safetrack-notify-listen: mkdtemp");
    return 1;
  }
  const std::string dir = dir_template;
  const std::string path = dir + "/notify";
  const int fd = socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::strncpy(addr.sun_path, path.c_str(), sizeof addr.sun_path - 1);
  if (fd < 0 || bind(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) {
    std::perror("safetrack-notify-listen: notify socket");
    return 1;
  }

  // SIGINT/SIGTERM go to the command; this program ends when it does.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  sigprocmask(SIG_BLOCK, &signals, nullptr);

  const auto start = std::chrono::steady_clock::now();
  const pid_t child = fork();
  if (child < 0) {
    std::perror("safetrack-notify-listen: fork");
    return 1;
  }
  if (child == 0) {
    sigprocmask(SIG_UNBLOCK, &signals, nullptr);
    setenv("NOTIFY_SOCKET", path.c_str(), 1);
    if (watchdog_ms > 0) {
      setenv("WATCHDOG_USEC", std::to_string(static_cast<long long>(watchdog_ms) * 1000).c_str(),
             1);
      setenv("WATCHDOG_PID", std::to_string(getpid()).c_str(), 1);
    }
    std::vector<char*> args;
    for (std::string& a : command) args.push_back(a.data());
    args.push_back(nullptr);
    execvp(args[0], args.data());
    std::perror("safetrack-notify-listen: exec");
    _exit(127);
  }
  std::size_t pings = 0;
  double first_ping_s = -1.0;
  double last_ping_s = -1.0;
  double ready_s = -1.0;
  double longest_gap_s = 0.0;
  bool terminated = false;
  int status = 0;
  char buffer[4096];
  for (;;) {
    pollfd p{fd, POLLIN, 0};
    if (poll(&p, 1, 50) > 0) {
      const ssize_t n = recv(fd, buffer, sizeof buffer - 1, 0);
      if (n > 0) {
        const double t = seconds_since(start);
        const std::string text(buffer, static_cast<std::size_t>(n));
        std::printf("%8.3f s  %s\n", t, one_line(text).c_str());
        std::fflush(stdout);
        if (text.find("READY=1") != std::string::npos && ready_s < 0.0) ready_s = t;
        if (text.find("WATCHDOG=1") != std::string::npos) {
          const double since = last_ping_s >= 0.0 ? last_ping_s : ready_s;
          if (since >= 0.0) longest_gap_s = std::max(longest_gap_s, t - since);
          if (first_ping_s < 0.0) first_ping_s = t;
          last_ping_s = t;
          ++pings;
        }
      }
    }
    const timespec no_wait{0, 0};
    const int sig = sigtimedwait(&signals, nullptr, &no_wait);
    if (sig > 0) kill(child, sig);
    if (!terminated && duration_s > 0.0 && seconds_since(start) >= duration_s) {
      kill(child, SIGTERM);
      terminated = true;
    }
    if (waitpid(child, &status, WNOHANG) == child) break;
  }
  close(fd);
  std::filesystem::remove_all(dir);

  std::printf("notify-listen: %zu WATCHDOG=1 pings", pings);
  if (pings > 0) {
    std::printf(" from %.3f s to %.3f s, longest gap %.3f s (from READY on)", first_ping_s,
                last_ping_s, longest_gap_s);
  }
  std::printf("\n");
  if (watchdog_ms > 0 && longest_gap_s > 1e-3 * watchdog_ms) {
    std::printf("notify-listen: a gap above the %d ms watchdog: systemd would have restarted it\n",
                watchdog_ms);
  }
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  return 128 + (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
}
