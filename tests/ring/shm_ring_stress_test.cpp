// Two-thread stress of ShmRing: millions of checksummed, variable-length items through a small
// ring. The lossless and lossy runs share one mapping between the threads so that
// ThreadSanitizer sees both sides of every access; a third run uses two mappings, as two
// processes would. $SAFETRACK_RING_STRESS_ITEMS overrides the item count (default 10 million).
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <thread>

#include "ring_test_util.hpp"
#include "safetrack/ipc/shm_ring.hpp"

namespace safetrack::ipc {
namespace {

using test::ShmName;

constexpr std::size_t kSlotBytes = 128;
constexpr std::size_t kCapacity = 1024;
constexpr std::uint64_t kDefaultItems = 10'000'000;
// A stuck run fails instead of hanging ctest.
constexpr auto kDeadline = std::chrono::seconds(170);

ShmRing make_ring(const ShmName& name) {
  CreateOptions options;
  options.role = Role::kProducerConsumer;
  auto ring = ShmRing::create(name.str(), kSlotBytes, kCapacity, options);
  if (!ring) {
    ADD_FAILURE() << ring.error().message;
    std::abort();
  }
  return std::move(ring).value();
}

/// Tallies what the consumer saw.
struct Tally {
  std::uint64_t received{0};
  std::uint64_t bad_order{0};
  std::uint64_t bad_length{0};
  std::uint64_t bad_checksum{0};
  std::uint64_t bad_stamp{0};
  std::uint64_t last_sequence{0};

  /// `strict`: sequences must be consecutive; otherwise only strictly increasing (drops allowed).
  void see(std::span<const std::byte> payload, MonoTimeNs stamp, bool strict) {
    const test::Checked c = test::check_payload(payload, kSlotBytes);
    const bool in_order =
        received == 0 ? (!strict || c.sequence == 0)
                      : (strict ? c.sequence == last_sequence + 1 : c.sequence > last_sequence);
    bad_order += in_order ? 0 : 1;
    bad_length += c.length_ok ? 0 : 1;
    bad_checksum += c.checksum_ok ? 0 : 1;
    bad_stamp += stamp == static_cast<MonoTimeNs>(c.sequence) ? 0 : 1;
    last_sequence = c.sequence;
    ++received;
  }
  void expect_clean() const {
    EXPECT_EQ(bad_order, 0U);
    EXPECT_EQ(bad_length, 0U);
    EXPECT_EQ(bad_checksum, 0U);
    EXPECT_EQ(bad_stamp, 0U);
  }
};

void report(const char* what, std::uint64_t items, std::chrono::steady_clock::duration elapsed) {
  const double seconds = std::chrono::duration<double>(elapsed).count();
  std::printf("[ stress   ] %s: %llu items in %.2f s (%.1f M items/s)\n", what,
              static_cast<unsigned long long>(items), seconds, items / seconds / 1e6);
}

/// Lossless producer: retries on full. Even sequences use the zero-copy claim/commit path, odd
/// ones try_push. Returns the number of refused attempts.
std::uint64_t produce_lossless(ShmRing& ring, std::uint64_t items, const std::atomic<bool>& stop) {
  std::array<std::byte, kSlotBytes> buffer{};
  std::uint64_t refused = 0;
  test::Backoff backoff;
  for (std::uint64_t seq = 0; seq < items && !stop.load(std::memory_order_relaxed); ++seq) {
    const auto stamp = static_cast<MonoTimeNs>(seq);
    if (seq % 2 == 0) {
      std::span<std::byte> slot = ring.try_claim();
      while (slot.empty() && !stop.load(std::memory_order_relaxed)) {
        ++refused;
        backoff.pause();
        slot = ring.try_claim();
      }
      if (!slot.empty()) {
        ring.commit(test::make_payload(seq, kSlotBytes, slot), stamp);
      }
    } else {
      const std::size_t bytes = test::make_payload(seq, kSlotBytes, buffer);
      while (!ring.try_push(std::span(buffer).first(bytes), stamp) &&
             !stop.load(std::memory_order_relaxed)) {
        ++refused;
        backoff.pause();
      }
    }
    backoff.reset();
  }
  return refused;
}

/// Consumes `items` items, rotating through consume_all batch limits and try_pop.
Tally consume_lossless(ShmRing& ring, std::uint64_t items, std::atomic<bool>& stop) {
  Tally tally;
  test::Backoff backoff;
  const auto deadline = std::chrono::steady_clock::now() + kDeadline;
  const auto see = [&](std::span<const std::byte> p, MonoTimeNs stamp) {
    tally.see(p, stamp, /*strict=*/true);
  };
  constexpr std::size_t kLimits[] = {ShmRing::kAllPending, 1, 7, 64};
  for (std::uint64_t round = 0; tally.received < items; ++round) {
    std::size_t got = 0;
    if (round % 5 == 4) {
      got = ring.try_pop(see) ? 1 : 0;
    } else {
      got = ring.consume_all(see, kLimits[round % 4]);
    }
    if (got == 0) {
      backoff.pause();
      if ((round & 0xFFF) == 0 && std::chrono::steady_clock::now() > deadline) {
        ADD_FAILURE() << "consumer stuck after " << tally.received << " items";
        break;
      }
    } else {
      backoff.reset();
    }
  }
  stop.store(true);
  return tally;
}

// >= 10M items through a 1024-slot ring with a producer that retries on full: every item arrives
// exactly once, in order, with its length, checksum and stamp intact; the counters add up.
TEST(ShmRingStressTest, LosslessItemsArriveInOrderAndIntact) {
  const std::uint64_t items = test::stress_items(kDefaultItems);
  ShmName name;
  ShmRing ring = make_ring(name);
  std::atomic<bool> stop{false};
  std::uint64_t refused = 0;
  const auto start = std::chrono::steady_clock::now();
  std::thread producer([&] { refused = produce_lossless(ring, items, stop); });
  const Tally tally = consume_lossless(ring, items, stop);
  producer.join();
  report("lossless", tally.received, std::chrono::steady_clock::now() - start);

  EXPECT_EQ(tally.received, items);
  tally.expect_clean();
  const RingStatus status = ring.status();
  EXPECT_EQ(status.pushed, items);
  EXPECT_EQ(status.popped, items);
  EXPECT_EQ(status.depth, 0U);
  EXPECT_EQ(status.dropped_full, refused);
  EXPECT_EQ(status.dropped_oversize, 0U);
  EXPECT_EQ(status.corrupt_slots, 0U);
  EXPECT_EQ(status.last_popped_ns, static_cast<MonoTimeNs>(items - 1));
}

// A producer that never waits: on full it drops the item (its sequence number is burnt) and goes
// on until `items` were accepted. The consumer stalls now and then to force drops. Sequences
// arrive strictly increasing and intact, and pushed == popped, pushed + dropped == attempts.
TEST(ShmRingStressTest, LossyProducerDropsButNeverReordersOrCorrupts) {
  const std::uint64_t items = test::stress_items(kDefaultItems);
  ShmName name;
  ShmRing ring = make_ring(name);
  std::atomic<bool> stop{false};
  std::uint64_t attempts = 0;
  std::uint64_t drops = 0;
  const auto start = std::chrono::steady_clock::now();
  std::thread producer([&] {
    std::array<std::byte, kSlotBytes> buffer{};
    test::Backoff backoff;
    std::uint64_t accepted = 0;
    while (accepted < items && !stop.load(std::memory_order_relaxed)) {
      const std::uint64_t seq = attempts++;
      const std::size_t bytes = test::make_payload(seq, kSlotBytes, buffer);
      if (ring.try_push(std::span(buffer).first(bytes), static_cast<MonoTimeNs>(seq))) {
        ++accepted;
        backoff.reset();
      } else {
        ++drops;
        backoff.pause();  // keep a two-core machine usable; the item is lost either way
      }
    }
  });

  Tally tally;
  test::Backoff backoff;
  const auto deadline = start + kDeadline;
  const std::uint64_t stall_every = std::max<std::uint64_t>(items / 16, 1024);
  std::uint64_t next_stall = stall_every;
  while (tally.received < items) {
    const std::size_t got = ring.consume_all(
        [&](std::span<const std::byte> p, MonoTimeNs stamp) { tally.see(p, stamp, false); });
    if (got == 0) {
      backoff.pause();
      if (std::chrono::steady_clock::now() > deadline) {
        ADD_FAILURE() << "consumer stuck after " << tally.received << " items";
        break;
      }
    }
    if (tally.received >= next_stall) {
      next_stall += stall_every;
      std::this_thread::sleep_for(std::chrono::milliseconds(1));  // the producer must drop now
    }
  }
  stop.store(true);
  producer.join();
  report("lossy", tally.received, std::chrono::steady_clock::now() - start);

  EXPECT_EQ(tally.received, items);
  tally.expect_clean();
  const RingStatus status = ring.status();
  EXPECT_EQ(status.pushed, items);
  EXPECT_EQ(status.popped, items);
  EXPECT_EQ(status.dropped_full, drops);
  EXPECT_EQ(status.pushed + status.dropped_full, attempts);
  EXPECT_GT(drops, 0U) << "the consumer stalls should have forced drops";
  std::printf("[ stress   ] lossy: %llu attempts, %llu dropped\n",
              static_cast<unsigned long long>(attempts), static_cast<unsigned long long>(drops));
}

// Producer and consumer on two separate mappings of the segment (as two processes have): the
// indices and slots work through different virtual addresses.
TEST(ShmRingStressTest, TwoMappingsLossless) {
  const std::uint64_t items = test::stress_items(kDefaultItems) / 10;
  ShmName name;
  CreateOptions options;
  options.role = Role::kConsumer;
  auto consumer = ShmRing::create(name.str(), kSlotBytes, kCapacity, options);
  ASSERT_TRUE(consumer) << consumer.error().message;
  auto producer = ShmRing::attach(name.str(), Role::kProducer, kSlotBytes, kCapacity);
  ASSERT_TRUE(producer) << producer.error().message;
  std::atomic<bool> stop{false};
  const auto start = std::chrono::steady_clock::now();
  std::thread producer_thread([&] { (void)produce_lossless(*producer, items, stop); });
  const Tally tally = consume_lossless(*consumer, items, stop);
  producer_thread.join();
  report("two mappings", tally.received, std::chrono::steady_clock::now() - start);
  EXPECT_EQ(tally.received, items);
  tally.expect_clean();
  EXPECT_EQ(consumer->status().popped, items);
}

}  // namespace
}  // namespace safetrack::ipc
