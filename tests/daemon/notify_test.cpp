// Tests of Notifier and watchdog_interval() against FakeSystemd, which plays systemd's part of
// the sd_notify protocol on a real AF_UNIX datagram socket.
#include "safetrack/daemon/notify.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>

#include "fake_systemd.hpp"

namespace safetrack::daemon {
namespace {

using namespace std::chrono_literals;
using testing::FakeSystemd;

class NotifierTest : public ::testing::Test {
 protected:
  void SetUp() override { systemd_.export_env(); }
  void TearDown() override { FakeSystemd::unset_env(); }

  FakeSystemd systemd_;
  Notifier notifier_;
};

// Confirms READY=1 arrives, with its STATUS in the same datagram, sent by this process.
TEST_F(NotifierTest, ReadyArrives) {
  ASSERT_TRUE(Notifier::enabled());
  const NotifyResult r = notifier_.ready("fusing 2 sensors");
  ASSERT_TRUE(r.has_value()) << r.error().message();
  EXPECT_TRUE(r.value());
  const auto m = systemd_.wait_for("READY=1", 2s);
  ASSERT_TRUE(m.has_value());
  EXPECT_EQ(m->value("STATUS"), "fusing 2 sensors");
  EXPECT_EQ(m->sender_pid, getpid());
}

// Confirms WATCHDOG=1 arrives once per call.
TEST_F(NotifierTest, WatchdogArrivesOncePerCall) {
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(notifier_.watchdog().has_value());
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(systemd_.wait_for("WATCHDOG=1", 2s)) << i;
  EXPECT_EQ(systemd_.count("WATCHDOG=1"), 3U);
}

// Confirms STOPPING=1 and STATUS= arrive, and newlines cannot split the status.
TEST_F(NotifierTest, StoppingAndStatusArrive) {
  ASSERT_TRUE(notifier_.status("sensor front_left stale\nsecond line").has_value());
  ASSERT_TRUE(notifier_.stopping().has_value());
  const auto status = systemd_.wait_for("STATUS=sensor front_left stale second line", 2s);
  ASSERT_TRUE(status.has_value());
  ASSERT_TRUE(systemd_.wait_for("STOPPING=1", 2s).has_value());
  // Order is kept: STATUS came first.
  ASSERT_EQ(systemd_.messages().size(), 2U);
  EXPECT_TRUE(systemd_.messages()[1].has("STOPPING=1"));
}

// Confirms EXTEND_TIMEOUT_USEC carries the value in microseconds.
TEST_F(NotifierTest, ExtendTimeout) {
  ASSERT_TRUE(notifier_.extend_timeout(3s).has_value());
  const auto m = systemd_.wait_for("EXTEND_TIMEOUT_USEC=3000000", 2s);
  EXPECT_TRUE(m.has_value());
}

// Confirms that outside systemd every call is a harmless "not sent".
TEST(NotifierOutsideSystemd, CallsReportNotSent) {
  FakeSystemd::unset_env();
  EXPECT_FALSE(Notifier::enabled());
  const Notifier n;
  const NotifyResult r = n.ready();
  ASSERT_TRUE(r.has_value());
  EXPECT_FALSE(r.value());
  EXPECT_FALSE(watchdog_interval().has_value());
}

// Confirms a NOTIFY_SOCKET nobody listens on gives an error, not a crash.
TEST(NotifierOutsideSystemd, DeadSocketIsAnError) {
  setenv("NOTIFY_SOCKET", "/nonexistent/notify", 1);
  const NotifyResult r = Notifier{}.watchdog();
  FakeSystemd::unset_env();
  EXPECT_FALSE(r.has_value());
}

// Confirms the ping interval is half of WATCHDOG_USEC, and absent without it.
TEST(WatchdogInterval, HalfOfWatchdogUsec) {
  FakeSystemd systemd;
  systemd.export_env(2s);
  const auto interval = watchdog_interval();
  FakeSystemd::unset_env();
  ASSERT_TRUE(interval.has_value());
  EXPECT_EQ(*interval, std::chrono::microseconds(1'000'000));
  systemd.export_env();
  EXPECT_FALSE(watchdog_interval().has_value());
  FakeSystemd::unset_env();
}

// Confirms WATCHDOG_USEC meant for another process (WATCHDOG_PID) is ignored.
TEST(WatchdogInterval, OtherProcessPidIgnored) {
  setenv("WATCHDOG_USEC", "2000000", 1);
  setenv("WATCHDOG_PID", std::to_string(getpid() + 1).c_str(), 1);
  const auto interval = watchdog_interval();
  FakeSystemd::unset_env();
  EXPECT_FALSE(interval.has_value());
}

// Confirms the helper's environment for a child process.
TEST(FakeSystemdHelper, ChildEnvironment) {
  FakeSystemd systemd;
  const auto env = systemd.child_env(4s);
  ASSERT_EQ(env.size(), 2U);
  EXPECT_EQ(env[0], "NOTIFY_SOCKET=" + systemd.socket_path());
  EXPECT_EQ(env[1], "WATCHDOG_USEC=4000000");
}

// Confirms waiting for a message that never comes returns within its timeout.
TEST(FakeSystemdHelper, WaitIsBounded) {
  FakeSystemd systemd;
  const auto start = std::chrono::steady_clock::now();
  EXPECT_FALSE(systemd.wait_for("READY=1", 100ms).has_value());
  EXPECT_LT(std::chrono::steady_clock::now() - start, 10s);
}

}  // namespace
}  // namespace safetrack::daemon
