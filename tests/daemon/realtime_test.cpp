// Tests of the real-time set-up: every failure to get privileges is a warning, never a crash;
// the periodic timer keeps an absolute schedule (asserted on counts, not on timing thresholds).
#include "safetrack/daemon/realtime.hpp"

#include <gtest/gtest.h>
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/resource.h>
#include <unistd.h>

#include <chrono>
#include <string>
#include <thread>
#include <vector>

namespace safetrack::daemon {
namespace {

using namespace std::chrono_literals;

/// Runs `f` on a fresh thread, so scheduling changes never leak into the test runner's thread.
template <typename F>
void on_own_thread(F f) {
  std::thread t(f);
  t.join();
}

std::string thread_name() {
  char name[16] = {};
  pthread_getname_np(pthread_self(), name, sizeof(name));
  return name;
}

// Confirms the time-sharing policy is applied without warnings, with the name set and cut to the
// kernel's 15 characters.
TEST(ApplyThreadPolicy, OtherSucceeds) {
  on_own_thread([] {
    const auto warnings = apply_thread_policy(ThreadConfig{}, "fusion_loop_with_a_long_name");
    EXPECT_TRUE(warnings.empty()) << warnings.front();
    EXPECT_EQ(thread_name(), "fusion_loop_wit");
    EXPECT_EQ(sched_getscheduler(0), SCHED_OTHER);
  });
}

// Confirms SCHED_FIFO either takes effect or yields a warning; it never throws.
TEST(ApplyThreadPolicy, FifoAppliesOrWarns) {
  on_own_thread([] {
    ThreadConfig fifo;
    fifo.policy = SchedPolicy::kFifo;
    fifo.priority = 1;
    std::vector<std::string> warnings;
    EXPECT_NO_THROW(warnings = apply_thread_policy(fifo, "rt_test"));
    int policy = -1;
    sched_param param{};
    ASSERT_EQ(pthread_getschedparam(pthread_self(), &policy, &param), 0);
    if (warnings.empty()) {
      EXPECT_EQ(policy, SCHED_FIFO);
      EXPECT_EQ(param.sched_priority, 1);
    } else {
      EXPECT_NE(policy, SCHED_FIFO);
      EXPECT_NE(warnings.front().find("SCHED_FIFO"), std::string::npos) << warnings.front();
    }
    // Back to time-sharing is always allowed.
    EXPECT_TRUE(apply_thread_policy(ThreadConfig{}, "rt_test").empty());
    EXPECT_EQ(sched_getscheduler(0), SCHED_OTHER);
  });
}

/// Child side of FifoWithoutPrivilegeWarns: exit 0 when the warning is as expected.
[[noreturn]] void fifo_without_privilege_child() {
  const rlimit none{0, 0};
  setrlimit(RLIMIT_RTPRIO, &none);
  if (getuid() == 0 && (setgid(65534) != 0 || setuid(65534) != 0)) _exit(3);
  ThreadConfig fifo;
  fifo.policy = SchedPolicy::kFifo;
  fifo.priority = 10;
  const auto w = apply_thread_policy(fifo, "nopriv");
  const bool ok =
      w.size() == 1 && w[0].find("cannot set SCHED_FIFO priority 10") != std::string::npos &&
      w[0].find("CAP_SYS_NICE") != std::string::npos && sched_getscheduler(0) == SCHED_OTHER;
  _exit(ok ? 0 : 1);
}

// Confirms that without privileges (no CAP_SYS_NICE, RLIMIT_RTPRIO 0) SCHED_FIFO is one warning
// naming the policy, the priority and the remedy, and the thread stays time-sharing. Runs in a
// child process that gives up root, so the test machine's privileges do not matter.
TEST(ApplyThreadPolicyDeathTest, FifoWithoutPrivilegeWarns) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_EXIT(fifo_without_privilege_child(), ::testing::ExitedWithCode(0), "");
}

// Confirms a priority the policy does not have is a warning, not an attempt.
TEST(ApplyThreadPolicy, PriorityOutsidePolicyRangeWarns) {
  on_own_thread([] {
    ThreadConfig fifo;
    fifo.policy = SchedPolicy::kFifo;
    fifo.priority = 150;
    const auto warnings = apply_thread_policy(fifo, "prio_test");
    ASSERT_EQ(warnings.size(), 1U);
    EXPECT_NE(warnings[0].find("priority 150 is outside [1, 99]"), std::string::npos)
        << warnings[0];
    EXPECT_EQ(sched_getscheduler(0), SCHED_OTHER);
  });
}

// Confirms a CPU that does not exist is a warning, and the affinity stays as it was.
TEST(ApplyThreadPolicy, InvalidCpuWarns) {
  on_own_thread([] {
    cpu_set_t before;
    ASSERT_EQ(pthread_getaffinity_np(pthread_self(), sizeof(before), &before), 0);
    ThreadConfig t;
    t.cpus = {1023};
    const auto warnings = apply_thread_policy(t, "cpu_test");
    ASSERT_EQ(warnings.size(), 2U);
    EXPECT_NE(warnings[0].find("CPU 1023 does not exist"), std::string::npos) << warnings[0];
    EXPECT_NE(warnings[1].find("affinity unchanged"), std::string::npos) << warnings[1];
    cpu_set_t after;
    ASSERT_EQ(pthread_getaffinity_np(pthread_self(), sizeof(after), &after), 0);
    EXPECT_TRUE(CPU_EQUAL(&before, &after));
  });
}

// Confirms a valid CPU is applied: the thread may then run on that CPU only.
TEST(ApplyThreadPolicy, ValidCpuApplied) {
  on_own_thread([] {
    cpu_set_t allowed;
    ASSERT_EQ(sched_getaffinity(0, sizeof(allowed), &allowed), 0);
    int cpu = 0;
    while (cpu < CPU_SETSIZE && !CPU_ISSET(static_cast<std::size_t>(cpu), &allowed)) ++cpu;
    ASSERT_LT(cpu, CPU_SETSIZE);
    ThreadConfig t;
    t.cpus = {cpu};
    const auto warnings = apply_thread_policy(t, "cpu_test");
    EXPECT_TRUE(warnings.empty()) << warnings.front();
    cpu_set_t got;
    ASSERT_EQ(pthread_getaffinity_np(pthread_self(), sizeof(got), &got), 0);
    EXPECT_EQ(CPU_COUNT(&got), 1);
    EXPECT_TRUE(CPU_ISSET(static_cast<std::size_t>(cpu), &got));
  });
}

// Confirms locking memory either works or warns, never throws; then undoes it.
TEST(LockMemory, LocksOrWarns) {
  std::optional<std::string> warning;
  EXPECT_NO_THROW(warning = lock_memory(64 * 1024));
  if (warning) {
    EXPECT_FALSE(warning->empty());
  } else {
    munlockall();
  }
}

// Confirms mono_now_ns() follows CLOCK_MONOTONIC and never goes back.
TEST(MonoNow, Monotonic) {
  const MonoTimeNs a = mono_now_ns();
  const MonoTimeNs b = mono_now_ns();
  EXPECT_GT(a, 0);
  EXPECT_GE(b, a);
}

// Confirms on-time cycles count wakeups and no overruns, on deadlines start + k * period.
TEST(PeriodicTimer, OnTimeCyclesHaveNoOverruns) {
  PeriodicTimer timer(2ms);
  for (int i = 0; i < 5; ++i) {
    timer.wait_next();
    EXPECT_GE(mono_now_ns(), timer.next_deadline_ns() - timer.period_ns());  // never early
  }
  EXPECT_EQ(timer.wakeups(), 5U);
  const std::int64_t k = (timer.next_deadline_ns() - timer.start_ns()) / timer.period_ns();
  EXPECT_EQ((timer.next_deadline_ns() - timer.start_ns()) % timer.period_ns(), 0);
  EXPECT_EQ(static_cast<std::uint64_t>(k), 1 + timer.wakeups() + timer.overruns());
}

// Confirms an overrun skips the missed deadlines and keeps the absolute schedule: a cycle that
// ran 4.5 periods late misses at least 4 deadlines, and the next deadline is still on the grid.
TEST(PeriodicTimer, OverrunSkipsMissedDeadlinesOnTheGrid) {
  const auto period = 10ms;
  PeriodicTimer timer(period);
  std::this_thread::sleep_for(period * 5 + period / 2);  // "the loop ran long"
  const std::uint64_t missed = timer.wait_next();
  EXPECT_GE(missed, 4U);
  EXPECT_EQ(timer.overruns(), missed);
  EXPECT_EQ(timer.wakeups(), 1U);
  EXPECT_EQ((timer.next_deadline_ns() - timer.start_ns()) % timer.period_ns(), 0);
  const std::int64_t k = (timer.next_deadline_ns() - timer.start_ns()) / timer.period_ns();
  EXPECT_EQ(static_cast<std::uint64_t>(k), 1 + timer.wakeups() + timer.overruns());
  EXPECT_GT(timer.next_deadline_ns(), mono_now_ns() - timer.period_ns());
}

// Confirms the schedule does not drift: whatever each cycle costs, after N waits the next
// deadline is exactly start + (1 + N + overruns) * period.
TEST(PeriodicTimer, NoDriftOverManyCycles) {
  PeriodicTimer timer(1ms);
  for (int i = 0; i < 20; ++i) {
    timer.wait_next();
    if (i % 5 == 0) std::this_thread::sleep_for(1500us);  // occasional long cycle
  }
  EXPECT_EQ(timer.wakeups(), 20U);
  EXPECT_EQ(timer.next_deadline_ns(),
            timer.start_ns() + static_cast<std::int64_t>(1 + timer.wakeups() + timer.overruns()) *
                                   timer.period_ns());
}

}  // namespace
}  // namespace safetrack::daemon
