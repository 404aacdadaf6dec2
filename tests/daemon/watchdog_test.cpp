// Tests of the watchdog supervision rule: WATCHDOG=1 only while the fusion heartbeat is fresh
// (the loop is alive and deciding, whatever it decides). Times are injected; nothing sleeps.
#include "safetrack/daemon/watchdog.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include "fake_systemd.hpp"
#include "safetrack/daemon/notify.hpp"

namespace safetrack::daemon {
namespace {

using namespace std::chrono_literals;

constexpr MonoTimeNs kMs = 1'000'000;
constexpr MonoTimeNs kT0 = 1'000 * kMs;  // an arbitrary monotonic start

// Confirms no ping before the fusion loop has beaten once.
TEST(WatchdogSupervisor, NoPingBeforeFirstBeat) {
  FusionHeartbeat hb;
  WatchdogSupervisor sup(hb, 500ms);
  const WatchdogDecision d = sup.tick(kT0);
  EXPECT_FALSE(d.ping);
  EXPECT_EQ(d.state, FusionState::kNotStarted);
}

// Confirms pings while fresh, none once the beat is older than the limit, and pings again
// after the loop resumes.
TEST(WatchdogSupervisor, StopsWhenStaleResumesWhenFresh) {
  FusionHeartbeat hb;
  WatchdogSupervisor sup(hb, 500ms);
  hb.beat(kT0);
  EXPECT_TRUE(sup.tick(kT0 + 100 * kMs).ping);
  EXPECT_TRUE(sup.tick(kT0 + 500 * kMs).ping);  // exactly at the limit: still fresh

  const WatchdogDecision stale = sup.tick(kT0 + 501 * kMs);
  EXPECT_FALSE(stale.ping);
  EXPECT_EQ(stale.state, FusionState::kStale);
  EXPECT_TRUE(stale.changed);
  EXPECT_EQ(stale.heartbeat_age_ns, 501 * kMs);
  EXPECT_FALSE(sup.tick(kT0 + 2000 * kMs).ping);
  EXPECT_FALSE(sup.tick(kT0 + 2000 * kMs).changed);  // still stale: no new log line

  hb.beat(kT0 + 2100 * kMs);
  const WatchdogDecision resumed = sup.tick(kT0 + 2150 * kMs);
  EXPECT_TRUE(resumed.ping);
  EXPECT_TRUE(resumed.changed);
  EXPECT_EQ(resumed.state, FusionState::kFresh);
  EXPECT_EQ(sup.pings(), 3U);
  EXPECT_EQ(sup.withheld(), 3U);
}

// Confirms the rule's edges, and a beat "from the future" counts as fresh.
TEST(WatchdogSupervisor, DecisionRule) {
  EXPECT_EQ(decide_watchdog(kT0, kT0 + 900 * kMs, 500ms).state, FusionState::kStale);
  EXPECT_EQ(decide_watchdog(0, kT0, 500ms).state, FusionState::kNotStarted);
  const WatchdogDecision future = decide_watchdog(kT0, kT0 - kMs, 500ms);
  EXPECT_TRUE(future.ping);
  EXPECT_EQ(future.heartbeat_age_ns, 0);
}

// Confirms the log line says what is happening and why.
TEST(WatchdogSupervisor, DescribeNamesAgeAndLimit) {
  FusionHeartbeat hb;
  WatchdogSupervisor sup(hb, 500ms);
  hb.beat(kT0);
  const WatchdogDecision d = sup.tick(kT0 + 612 * kMs);
  EXPECT_EQ(sup.describe(d),
            "fusion loop stale: last heartbeat 612 ms ago (limit 500 ms); withholding "
            "WATCHDOG=1");
}

// Confirms the whole chain: a beating thread, the supervisor, the Notifier and a fake systemd
// that sees WATCHDOG=1 only while the thread beats. Times are the supervisor's injected clock.
TEST(WatchdogSupervisor, EndToEndWithFakeSystemd) {
  testing::FakeSystemd systemd;
  systemd.export_env();
  FusionHeartbeat hb;
  WatchdogSupervisor sup(hb, 500ms);
  const Notifier notifier;
  std::thread fusion([&hb] {
    for (int i = 1; i <= 5; ++i) hb.beat(kT0 + i * 10 * kMs);  // beats up to t0 + 50 ms
  });
  fusion.join();
  for (const MonoTimeNs t : {kT0 + 100 * kMs, kT0 + 400 * kMs, kT0 + 700 * kMs, kT0 + 900 * kMs}) {
    if (sup.tick(t).ping) {
      ASSERT_TRUE(notifier.watchdog().has_value());
    }
  }
  systemd.poll(200ms);
  testing::FakeSystemd::unset_env();
  EXPECT_EQ(systemd.count("WATCHDOG=1"), 2U);  // at +100 and +400 ms; stale from +551 ms
}

}  // namespace
}  // namespace safetrack::daemon
