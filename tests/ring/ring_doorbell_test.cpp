// The rings' doorbell: RingWaitSet sleeps the consumer until a commit to any of its rings, from
// another thread or another process, and the producer's commit wakes it only when it waits.
// No timing thresholds: deadlines are bounds far beyond any real wake-up, and what is asserted
// is how a wait ended (kReady/kTimedOut) and counts.
#include <gtest/gtest.h>
#include <sched.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <random>
#include <span>
#include <string>
#include <thread>
#include <vector>

#include "ring_test_util.hpp"
#include "safetrack/ipc/shm_ring.hpp"

namespace safetrack::ipc {
namespace {

using test::now_ns;
using test::ShmName;

constexpr std::size_t kSlotBytes = 64;
constexpr std::size_t kCapacity = 16;
/// A bound no real wake-up comes near: reaching it means the wake-up was lost.
constexpr MonoTimeNs kBoundNs = 20'000'000'000;

ShmRing make_consumer(const ShmName& name, Role role = Role::kProducerConsumer) {
  auto ring = ShmRing::create(name.str(), kSlotBytes, kCapacity, CreateOptions{.role = role});
  EXPECT_TRUE(ring.has_value()) << (ring ? "" : ring.error().message);
  return std::move(*ring);
}

bool push_one(ShmRing& ring, std::uint64_t value) {
  std::array<std::byte, sizeof value> bytes{};
  std::memcpy(bytes.data(), &value, sizeof value);
  return ring.try_push(bytes, static_cast<MonoTimeNs>(value));
}

/// Spins (yielding) until the consumer of `ring` announced a wait; false after the bound.
bool await_announcement(const ShmRing& ring) {
  const MonoTimeNs until = now_ns() + kBoundNs;
  while (!ring.status().consumer_waiting) {
    if (now_ns() > until) return false;
    ::sched_yield();
  }
  return true;
}

/// State letter of a thread or process ('S': asleep), from /proc/<pid>/task/<tid>/stat.
char task_state(pid_t pid, pid_t tid) {
  const std::string path =
      "/proc/" + std::to_string(pid) + "/task/" + std::to_string(tid) + "/stat";
  std::FILE* f = std::fopen(path.c_str(), "r");
  if (f == nullptr) return '?';
  char line[512] = {};
  const std::size_t n = std::fread(line, 1, sizeof line - 1, f);
  std::fclose(f);
  const char* paren = std::strrchr(line, ')');  // the name may contain spaces
  return n > 0 && paren != nullptr && paren[1] == ' ' ? paren[2] : '?';
}

/// After the announcement: spins until the consumer thread is asleep in the kernel, so the
/// commit that follows can only reach it through FUTEX_WAKE. false after the bound.
bool await_asleep(const ShmRing& ring, pid_t pid, pid_t tid) {
  if (!await_announcement(ring)) return false;
  const MonoTimeNs until = now_ns() + kBoundNs;
  while (task_state(pid, tid) != 'S') {
    if (now_ns() > until) return false;
    ::sched_yield();
  }
  return true;
}

WaitSetOptions mode(bool fallback) {
  WaitSetOptions o;
  o.force_fallback = fallback;
  o.fallback_poll_ns = 200'000;
  return o;
}

class DoorbellTest : public ::testing::TestWithParam<bool> {};  // true: the polling fallback

// This kernel (Debian 12: 6.1, the CI host newer) has futex_waitv; the set says which mode it is
// in, in the one line the daemon logs.
TEST(DoorbellProbeTest, FutexWaitvIsAvailableAndDescribed) {
  RingWaitSet waits;
  EXPECT_TRUE(waits.uses_futex()) << waits.describe();
  EXPECT_NE(waits.describe().find("futex_waitv"), std::string::npos);
  RingWaitSet forced(mode(true));
  EXPECT_FALSE(forced.uses_futex());
  EXPECT_NE(forced.describe().find("polling"), std::string::npos) << forced.describe();
}

// A producer-only handle cannot be waited on; a consumer can, up to kMaxRings.
TEST(DoorbellProbeTest, OnlyConsumersAreAdded) {
  ShmName name;
  auto owner =
      ShmRing::create(name.str(), kSlotBytes, kCapacity, CreateOptions{.role = Role::kProducer});
  ASSERT_TRUE(owner.has_value());
  RingWaitSet waits;
  EXPECT_FALSE(waits.add(*owner));
  EXPECT_EQ(waits.size(), 0U);
}

// Nothing committed: the wait ends at its deadline, not before, and says so.
TEST_P(DoorbellTest, TimesOutWhenNothingComes) {
  ShmName name;
  ShmRing ring = make_consumer(name);
  RingWaitSet waits(mode(GetParam()));
  ASSERT_TRUE(waits.add(ring));
  const MonoTimeNs deadline = now_ns() + 20'000'000;
  EXPECT_EQ(waits.wait_until(deadline), WaitResult::kTimedOut);
  EXPECT_GE(now_ns(), deadline);
  EXPECT_FALSE(ring.status().consumer_waiting);  // the announcement is withdrawn
  // A deadline already past returns at once, still a timeout.
  EXPECT_EQ(waits.wait_until(now_ns() - 1), WaitResult::kTimedOut);
}

// Items already pending: no sleep at all.
TEST_P(DoorbellTest, PendingItemsReturnAtOnce) {
  ShmName name;
  ShmRing ring = make_consumer(name);
  RingWaitSet waits(mode(GetParam()));
  ASSERT_TRUE(waits.add(ring));
  ASSERT_TRUE(push_one(ring, 1));
  EXPECT_EQ(waits.wait_until(now_ns() + kBoundNs), WaitResult::kReady);
  EXPECT_EQ(waits.sleeps(), 0U);
  EXPECT_FALSE(ring.status().consumer_waiting);
}

// A commit from another thread wakes a consumer that is asleep (it announced before the push).
TEST_P(DoorbellTest, WakesOnCommitFromAnotherThread) {
  ShmName name;
  ShmRing ring = make_consumer(name);
  RingWaitSet waits(mode(GetParam()));
  ASSERT_TRUE(waits.add(ring));
  WaitResult result = WaitResult::kTimedOut;
  std::atomic<pid_t> tid{0};
  std::thread consumer([&] {
    tid.store(::gettid());
    result = waits.wait_until(now_ns() + kBoundNs);
  });
  while (tid.load() == 0) ::sched_yield();
  if (!GetParam()) {
    EXPECT_TRUE(await_asleep(ring, ::getpid(), tid.load()));  // asleep in futex_waitv
  }
  EXPECT_TRUE(push_one(ring, 7));
  consumer.join();
  EXPECT_EQ(result, WaitResult::kReady);
  std::uint64_t got = 0;
  EXPECT_EQ(ring.consume_all([&](std::span<const std::byte> p) { std::memcpy(&got, p.data(), 8); }),
            1U);
  EXPECT_EQ(got, 7U);
}

// Three rings, the commit lands on the last one: the wait covers all of them.
TEST_P(DoorbellTest, WaitsOnSeveralRings) {
  ShmName a("_a");
  ShmName b("_b");
  ShmName c("_c");
  std::array<ShmRing, 3> rings{make_consumer(a), make_consumer(b), make_consumer(c)};
  RingWaitSet waits(mode(GetParam()));
  for (ShmRing& r : rings) ASSERT_TRUE(waits.add(r));
  for (std::size_t target : {2U, 0U, 1U}) {
    WaitResult result = WaitResult::kTimedOut;
    std::atomic<pid_t> tid{0};
    std::thread consumer([&] {
      tid.store(::gettid());
      result = waits.wait_until(now_ns() + kBoundNs);
    });
    while (tid.load() == 0) ::sched_yield();
    if (!GetParam()) {
      for (const ShmRing& r : rings) EXPECT_TRUE(await_asleep(r, ::getpid(), tid.load()));
    }
    EXPECT_TRUE(push_one(rings[target], target));
    consumer.join();
    EXPECT_EQ(result, WaitResult::kReady) << target;
    for (std::size_t i = 0; i < rings.size(); ++i) {
      EXPECT_EQ(rings[i].consume_all([](std::span<const std::byte>) {}), i == target ? 1U : 0U);
    }
  }
}

// No lost wake-up: the producer commits at random moments relative to the consumer's announce /
// re-check / sleep sequence (right after it consumed, with a random spin first), one item at a
// time or a few. Every wait must end kReady (a lost wake-up would sleep to the 20 s bound and
// count as a timeout) and every item must arrive.
TEST_P(DoorbellTest, NoLostWakeupUnderStress) {
  const std::uint64_t total = GetParam() ? 3'000 : test::stress_items(10'000'000) / 200;
  ShmName name;
  ShmRing ring = make_consumer(name);
  RingWaitSet waits(mode(GetParam()));
  ASSERT_TRUE(waits.add(ring));
  std::atomic<std::uint64_t> consumed{0};
  std::atomic<bool> stop{false};
  std::uint64_t pushed = 0;
  std::uint64_t refused = 0;
  std::thread producer([&] {
    std::mt19937 rng(12345);
    std::uniform_int_distribution<int> spin(0, 2000);
    std::uniform_int_distribution<std::uint64_t> burst(1, 3);
    while (pushed < total && !stop.load()) {
      // Wait until the consumer has taken everything, so the next commit meets it on its way
      // to sleep (or asleep).
      while (consumed.load(std::memory_order_acquire) < pushed && !stop.load()) ::sched_yield();
      for (int i = spin(rng); i > 0; --i) {
        std::atomic_signal_fence(std::memory_order_seq_cst);
      }
      for (std::uint64_t n = std::min(burst(rng), total - pushed); n > 0; --n) {
        if (push_one(ring, pushed)) {
          ++pushed;
        } else {
          ++refused;  // cannot happen: at most 3 of 16 slots are in use
        }
      }
    }
  });
  std::uint64_t timeouts = 0;
  std::uint64_t next = 0;
  std::uint64_t out_of_order = 0;
  while (next < total) {
    if (waits.wait_until(now_ns() + kBoundNs) == WaitResult::kTimedOut) {
      ++timeouts;
      break;  // lost: stop instead of waiting the bound once more per item
    }
    ring.consume_all([&](std::span<const std::byte> p) {
      std::uint64_t v = 0;
      std::memcpy(&v, p.data(), sizeof v);
      if (v != next) ++out_of_order;
      ++next;
    });
    consumed.store(next, std::memory_order_release);
  }
  stop.store(true);
  producer.join();
  EXPECT_EQ(timeouts, 0U) << "a wait slept to its bound with items committed: lost wake-up";
  EXPECT_EQ(out_of_order, 0U);
  EXPECT_EQ(refused, 0U);
  EXPECT_EQ(next, total);
  EXPECT_EQ(pushed, total);
  EXPECT_GT(waits.sleeps(), 0U);  // the race was exercised: the consumer did go to sleep
}

// Across processes: a forked producer attaches and commits to the second of two rings, each
// time after the parent announced its wait; the parent sleeps in futex_waitv and is woken by the
// child's FUTEX_WAKE on the shared word. Every round must end kReady, every item arrive.
TEST_P(DoorbellTest, WakesOnCommitFromAnotherProcess) {
  constexpr std::uint64_t kRounds = 300;
  ShmName first("_first");
  ShmName second("_second");
  ShmRing idle = make_consumer(first, Role::kConsumer);
  ShmRing ring = make_consumer(second, Role::kConsumer);
  RingWaitSet waits(mode(GetParam()));
  ASSERT_TRUE(waits.add(idle));
  ASSERT_TRUE(waits.add(ring));
  const bool polling = GetParam();
  const pid_t parent = ::getpid();
  const pid_t child = ::fork();
  if (child == 0) {
    int code = 0;
    {
      auto producer = ShmRing::attach(second.str(), Role::kProducer, kSlotBytes, kCapacity);
      if (!producer) ::_exit(10);
      for (std::uint64_t i = 0; i < kRounds && code == 0; ++i) {
        // Alternate: commit once the parent announced (asleep), or as soon as it consumed.
        const MonoTimeNs until = now_ns() + kBoundNs;
        while (producer->status().popped < i) {
          if (now_ns() > until) code = 12;
          ::sched_yield();
        }
        if (!polling && i % 2 == 0 && !await_asleep(*producer, parent, parent)) code = 13;
        if (!push_one(*producer, i)) code = 14;
      }
    }
    ::_exit(code);
  }
  std::uint64_t next = 0;
  std::uint64_t timeouts = 0;
  std::uint64_t out_of_order = 0;
  while (next < kRounds) {
    if (waits.wait_until(now_ns() + kBoundNs) == WaitResult::kTimedOut) {
      ++timeouts;
      break;
    }
    EXPECT_EQ(idle.consume_all([](std::span<const std::byte>) {}), 0U);
    ring.consume_all([&](std::span<const std::byte> p) {
      std::uint64_t v = 0;
      std::memcpy(&v, p.data(), sizeof v);
      if (v != next) ++out_of_order;
      ++next;
    });
  }
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << status;
  EXPECT_EQ(timeouts, 0U);
  EXPECT_EQ(out_of_order, 0U);
  EXPECT_EQ(next, kRounds);
}

INSTANTIATE_TEST_SUITE_P(Modes, DoorbellTest, ::testing::Values(false, true),
                         [](const auto& info) { return info.param ? "Polling" : "Futex"; });

}  // namespace
}  // namespace safetrack::ipc
