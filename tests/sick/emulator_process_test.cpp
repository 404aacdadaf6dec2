// safetrack-sick-emulator as a real child process: it prints its ephemeral port first, serves the
// driver, and exits promptly on SIGTERM and after --duration-s. Every wait is bounded.
#include <gtest/gtest.h>

#include <chrono>
#include <csignal>
#include <filesystem>
#include <string>
#include <thread>

#include "child_process.hpp"
#include "safetrack/drivers/sick/sick_driver.hpp"

namespace safetrack::drivers::sick {
namespace {

MonoTimeNs mono_now() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<MonoTimeNs>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

/// The first stdout line of the child (its port), waiting at most `timeout`.
int read_port(const test::ChildProcess& child, std::chrono::milliseconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
    const std::string out = child.stdout_text();
    const auto nl = out.find('\n');
    if (nl != std::string::npos) return std::stoi(out.substr(0, nl));
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return -1;
}

// --port 0: the chosen port is the first stdout line; the driver streams from it; SIGTERM ends
// the emulator with exit code 0 within a second.
TEST(SickEmulatorProcess, EphemeralPortServeAndSigterm) {
  const auto dir = test::make_temp_dir("sick_emulator");
  test::ChildProcess child(
      test::built_program(SAFETRACK_SICK_EMULATOR_PATH),
      {"--port", "0", "--rate-hz", "25", "--scenario", "walk_around", "--mount", "0.3,0,0.2,0",
       "--beams", "541", "--fov-deg", "270", "--model", "tim", "--duration-s", "30"},
      {}, dir, "emulator");
  const int port = read_port(child, std::chrono::milliseconds(5000));
  ASSERT_GT(port, 0) << child.stderr_text();
  SickParams p;
  p.host = "127.0.0.1";
  p.port = port;
  p.answer_timeout_s = 1.0;
  SickDriver d(p, SensorMount{});
  std::vector<ObstaclePoint> slot(1000);
  int batches = 0;
  const MonoTimeNs end = mono_now() + 5'000'000'000;
  while (batches < 5 && mono_now() < end) {
    if (d.acquire(mono_now(), slot).status == AcquireResult::Status::kBatch) ++batches;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  EXPECT_EQ(batches, 5) << to_string(d.last_fault().fault);
  EXPECT_EQ(d.last_scan().beams, 541U);
  child.send_signal(SIGTERM);
  const auto code = child.wait_for_exit(std::chrono::milliseconds(2000));
  ASSERT_TRUE(code.has_value());
  EXPECT_EQ(*code, 0);
  EXPECT_NE(child.stderr_text().find("scans sent"), std::string::npos);
  std::filesystem::remove_all(dir);
}

// --duration-s bounds the run even without a client or a signal.
TEST(SickEmulatorProcess, ExitsAfterDuration) {
  const auto dir = test::make_temp_dir("sick_emulator");
  test::ChildProcess child(test::built_program(SAFETRACK_SICK_EMULATOR_PATH),
                           {"--port", "0", "--cola-a", "--duration-s", "0.5"}, {}, dir, "emulator");
  const auto code = child.wait_for_exit(std::chrono::milliseconds(5000));
  ASSERT_TRUE(code.has_value());
  EXPECT_EQ(*code, 0);
  std::filesystem::remove_all(dir);
}

// Bad options are rejected with a message, not a crash.
TEST(SickEmulatorProcess, RejectsBadOptions) {
  const auto dir = test::make_temp_dir("sick_emulator");
  test::ChildProcess child(test::built_program(SAFETRACK_SICK_EMULATOR_PATH),
                           {"--port", "0", "--model", "lms9000"}, {}, dir, "emulator");
  const auto code = child.wait_for_exit(std::chrono::milliseconds(5000));
  ASSERT_TRUE(code.has_value());
  EXPECT_EQ(*code, 2);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace safetrack::drivers::sick
