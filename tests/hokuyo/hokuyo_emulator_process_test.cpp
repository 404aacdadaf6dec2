// The safetrack-hokuyo-emulator program as a real child process: the chosen port is the first
// line of stdout, it speaks SCIP on it, and it exits cleanly on SIGTERM and after --duration-s.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <csignal>
#include <filesystem>
#include <string>
#include <thread>

#include "child_process.hpp"

namespace safetrack::test {
namespace {

using namespace std::chrono_literals;

/// The first stdout line of `child` (the port), waiting at most `timeout`.
int read_port(ChildProcess& child, std::chrono::milliseconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
    const std::string out = child.stdout_text();
    if (const auto lf = out.find('\n'); lf != std::string::npos)
      return std::stoi(out.substr(0, lf));
    std::this_thread::sleep_for(10ms);
  }
  return -1;
}

/// Sends `command` to 127.0.0.1:port and returns what arrives within `timeout` until LF LF.
std::string ask(int port, const std::string& command, std::chrono::milliseconds timeout) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  std::string reply;
  if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)) == 0 &&
      ::send(fd, command.data(), command.size(), MSG_NOSIGNAL) ==
          static_cast<ssize_t>(command.size())) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (reply.find("\n\n") == std::string::npos && std::chrono::steady_clock::now() < end) {
      pollfd p{fd, POLLIN, 0};
      if (::poll(&p, 1, 20) <= 0) continue;
      char buf[512];
      const ssize_t n = ::recv(fd, buf, sizeof(buf), 0);
      if (n <= 0) break;
      reply.append(buf, static_cast<std::size_t>(n));
    }
  }
  ::close(fd);
  return reply;
}

// --port 0: the ephemeral port is printed first; VV is answered; SIGTERM ends it with 0.
TEST(HokuyoEmulatorProcess, PrintsPortAnswersAndExitsOnSigterm) {
  const auto dir = make_temp_dir("hokuyo-emulator");
  ChildProcess child(built_program(HOKUYO_EMULATOR_PATH), {"--port", "0", "--model", "ust-10lx"},
                     {}, dir, "emulator");
  const int port = read_port(child, 5000ms);
  ASSERT_GT(port, 0) << child.stderr_text();
  const std::string vv = ask(port, "VV\n", 2000ms);
  EXPECT_EQ(vv.rfind("VV\n00P\n", 0), 0U) << vv;
  EXPECT_NE(vv.find("UST-10LX"), std::string::npos) << vv;
  child.send_signal(SIGTERM);
  const auto code = child.wait_for_exit(3000ms);
  ASSERT_TRUE(code.has_value()) << "no exit after SIGTERM";
  EXPECT_EQ(*code, 0);
  std::filesystem::remove_all(dir);
}

// --duration-s ends the program by itself; bad options are refused with exit code 2.
TEST(HokuyoEmulatorProcess, ExitsAfterDurationAndRefusesBadOptions) {
  const auto dir = make_temp_dir("hokuyo-emulator");
  ChildProcess timed(built_program(HOKUYO_EMULATOR_PATH), {"--port", "0", "--duration-s", "0.3"},
                     {}, dir, "timed");
  const auto code = timed.wait_for_exit(5000ms);
  ASSERT_TRUE(code.has_value());
  EXPECT_EQ(*code, 0);
  ChildProcess bad(built_program(HOKUYO_EMULATOR_PATH), {"--port", "0", "--model", "lms111"}, {},
                   dir, "bad");
  const auto bad_code = bad.wait_for_exit(5000ms);
  ASSERT_TRUE(bad_code.has_value());
  EXPECT_EQ(*bad_code, 2);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace safetrack::test
