// LatestValue (ipc/shm/latest_value.hpp): the triple buffer the input thread hands odometry,
// joint states and plans through. Part of ring_test, so the TSan pass (-L ring) runs it.
#include "safetrack/ipc/latest_value.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cstdint>
#include <cstdlib>
#include <thread>

namespace safetrack::ipc {
namespace {

TEST(LatestValue, ReadsTheInitialValueUntilSomethingIsPublished) {
  LatestValue<int> v(7);
  EXPECT_FALSE(v.take());
  EXPECT_EQ(v.read(), 7);
}

TEST(LatestValue, TakeGivesTheNewestPublishedValueOnce) {
  LatestValue<int> v(0);
  v.write_slot() = 1;
  v.publish();
  v.write_slot() = 2;
  v.publish();  // 1 is overwritten before the consumer looks: only the newest matters
  ASSERT_TRUE(v.take());
  EXPECT_EQ(v.read(), 2);
  EXPECT_FALSE(v.take());
  EXPECT_EQ(v.read(), 2);
  v.write_slot() = 3;
  v.publish();
  ASSERT_TRUE(v.take());
  EXPECT_EQ(v.read(), 3);
}

TEST(LatestValue, ProducerNeverWritesTheSlotTheConsumerHolds) {
  LatestValue<int> v(0);
  v.write_slot() = 1;
  v.publish();
  ASSERT_TRUE(v.take());
  const int* held = &v.read();
  for (int i = 2; i < 10; ++i) {
    EXPECT_NE(&v.write_slot(), held);
    v.write_slot() = i;
    v.publish();
  }
  EXPECT_EQ(v.read(), 1);  // untouched while held
  ASSERT_TRUE(v.take());
  EXPECT_EQ(v.read(), 9);
}

/// A value that is torn if any of its words differ.
struct Block {
  std::array<std::uint64_t, 64> words{};
};

TEST(LatestValue, ConcurrentHandoffIsNeverTornAndNeverGoesBack) {
  const char* env = std::getenv("SAFETRACK_RING_STRESS_ITEMS");
  const std::uint64_t items = env != nullptr ? std::strtoull(env, nullptr, 10) : 2'000'000;
  LatestValue<Block> v;
  std::atomic<bool> done{false};
  std::thread producer([&] {
    for (std::uint64_t i = 1; i <= items; ++i) {
      v.write_slot().words.fill(i);
      v.publish();
    }
    done.store(true, std::memory_order_release);
  });
  std::uint64_t last = 0;
  std::uint64_t taken = 0;
  bool torn = false;
  bool went_back = false;
  for (;;) {
    const bool finished = done.load(std::memory_order_acquire);
    if (v.take()) {
      const Block& b = v.read();
      const std::uint64_t first = b.words[0];
      torn |= std::any_of(b.words.begin(), b.words.end(),
                          [first](std::uint64_t w) { return w != first; });
      went_back |= first <= last;
      last = first;
      ++taken;
    } else if (finished) {
      break;
    }
  }
  producer.join();
  EXPECT_FALSE(torn);
  EXPECT_FALSE(went_back);
  EXPECT_EQ(last, items);  // the last value published is always delivered
  EXPECT_GT(taken, 0U);
}

}  // namespace
}  // namespace safetrack::ipc
