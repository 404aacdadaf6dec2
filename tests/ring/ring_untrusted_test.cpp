// The ring is untrusted input: another process writes the segment, so the consumer validates
// every index and slot header it reads, skips and counts garbage, and resynchronises after
// impossible indices instead of wedging. Forged values are written through a second raw mapping,
// as a hostile or buggy process would.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "ring_test_util.hpp"
#include "safetrack/ipc/shm_ring.hpp"

namespace safetrack::ipc {
namespace {

using test::ShmName;

/// A writable raw mapping of a whole segment.
class RawSegment {
 public:
  explicit RawSegment(const std::string& name) {
    fd_ = ::shm_open(name.c_str(), O_RDWR, 0);
    EXPECT_GE(fd_, 0);
    struct stat file {};
    EXPECT_EQ(::fstat(fd_, &file), 0);
    bytes_ = static_cast<std::size_t>(file.st_size);
    void* base = ::mmap(nullptr, bytes_, PROT_READ | PROT_WRITE, MAP_SHARED, fd_, 0);
    EXPECT_NE(base, MAP_FAILED);
    base_ = static_cast<unsigned char*>(base);
  }
  ~RawSegment() {
    ::munmap(base_, bytes_);
    ::close(fd_);
  }
  RawSegment(const RawSegment&) = delete;
  RawSegment& operator=(const RawSegment&) = delete;
  detail::SegmentHeader* header() { return reinterpret_cast<detail::SegmentHeader*>(base_); }
  unsigned char* slot(std::uint64_t sequence) {
    const detail::SegmentHeader* h = header();
    return base_ + sizeof(detail::SegmentHeader) + (sequence & (h->capacity - 1)) * h->slot_stride;
  }
  unsigned char* base() { return base_; }
  std::size_t size() const { return bytes_; }

 private:
  int fd_{-1};
  unsigned char* base_{nullptr};
  std::size_t bytes_{0};
};

ShmRing make_ring(const ShmName& name, std::size_t slot_bytes, std::size_t capacity) {
  auto ring = ShmRing::create(name.str(), slot_bytes, capacity,
                              CreateOptions{.role = Role::kProducerConsumer});
  if (!ring) {
    ADD_FAILURE() << ring.error().message;
    std::abort();
  }
  return std::move(ring).value();
}

bool push_u64(ShmRing& ring, std::uint64_t value) {
  return ring.try_push(std::as_bytes(std::span<const std::uint64_t>(&value, 1)),
                       static_cast<MonoTimeNs>(value + 1));
}

std::vector<std::uint64_t> drain(ShmRing& ring) {
  std::vector<std::uint64_t> got;
  ring.consume_all([&](std::span<const std::byte> payload) {
    EXPECT_EQ(payload.size(), sizeof(std::uint64_t));
    std::uint64_t value = 0;
    std::memcpy(&value, payload.data(), std::min(payload.size(), sizeof value));
    got.push_back(value);
  });
  return got;
}

/// After damage, push and drain one item at a time: the ring must deliver again within a few
/// rounds (each resynchronisation costs at most the items pending at that moment).
std::uint64_t rounds_until_delivering(ShmRing& ring, std::uint64_t first_value) {
  for (std::uint64_t round = 0; round < 8; ++round) {
    const std::uint64_t value = first_value + round;
    const bool pushed = push_u64(ring, value);
    const std::vector<std::uint64_t> got = drain(ring);
    if (pushed && got.size() == 1 && got.front() == value) {
      return round;
    }
  }
  return 99;
}

// A head far ahead of the consumer (more than capacity) cannot come from a sound producer: the
// consumer hands out nothing, counts a resynchronisation, and the ring delivers again.
TEST(RingUntrustedTest, ForgedHeadFarAheadIsResynchronised) {
  ShmName name;
  ShmRing ring = make_ring(name, 64, 8);
  ASSERT_TRUE(push_u64(ring, 1));
  RawSegment raw(name.str());
  raw.header()->head.store(std::uint64_t{1} << 40);
  EXPECT_TRUE(drain(ring).empty());
  EXPECT_EQ(ring.index_resyncs_seen(), 1U);
  EXPECT_LE(rounds_until_delivering(ring, 100), 2U);
  EXPECT_GE(ring.status().consumer_resyncs, 1U);
  // Steady again: every further item arrives, nothing more is counted.
  const std::uint64_t resyncs = ring.index_resyncs_seen();
  for (std::uint64_t v = 200; v < 232; ++v) {
    ASSERT_TRUE(push_u64(ring, v));
    EXPECT_EQ(drain(ring), std::vector<std::uint64_t>{v});
  }
  EXPECT_EQ(ring.index_resyncs_seen(), resyncs);
}

// A head behind the consumer's tail (the ring "went back") is resynchronised as well.
TEST(RingUntrustedTest, ForgedHeadBehindTailIsResynchronised) {
  ShmName name;
  ShmRing ring = make_ring(name, 64, 8);
  for (std::uint64_t v = 0; v < 6; ++v) ASSERT_TRUE(push_u64(ring, v));
  EXPECT_EQ(drain(ring).size(), 6U);
  RawSegment raw(name.str());
  raw.header()->head.store(2);
  EXPECT_TRUE(drain(ring).empty());
  EXPECT_EQ(ring.index_resyncs_seen(), 1U);
  EXPECT_LE(rounds_until_delivering(ring, 100), 2U);
}

// A forged tail (ahead of head, or far behind it) would make the producer see a full ring
// forever. The producer refuses to believe it and re-publishes its head; the consumer, which
// alone writes tail, rewrites its own value: the ring delivers again.
TEST(RingUntrustedTest, ForgedTailDoesNotWedgeTheProducer) {
  for (const std::int64_t offset : {std::int64_t{1000}, std::int64_t{-1000}}) {
    SCOPED_TRACE(offset);
    ShmName name(std::to_string(offset > 0 ? 1 : 2));
    ShmRing ring = make_ring(name, 64, 8);
    for (std::uint64_t v = 0; v < 20; ++v) {
      ASSERT_TRUE(push_u64(ring, v));
      ASSERT_EQ(drain(ring).size(), 1U);
    }
    RawSegment raw(name.str());
    const auto forged = static_cast<std::uint64_t>(20 + offset);
    // On an empty ring, the consumer's next look repairs the shared tail.
    raw.header()->tail.store(forged);
    EXPECT_TRUE(drain(ring).empty());
    EXPECT_EQ(ring.index_resyncs_seen(), 1U);
    EXPECT_EQ(raw.header()->tail.load(), 20U);
    // With items in flight, the producer meets it first.
    raw.header()->tail.store(forged);
    // Fill past the producer's cached view so that it must read the forged tail.
    std::uint64_t refused = 0;
    for (std::uint64_t v = 0; v < 16; ++v) refused += push_u64(ring, 1000 + v) ? 0 : 1;
    EXPECT_GE(refused, 1U) << "the producer never looked at the forged tail";
    (void)drain(ring);
    (void)drain(ring);  // empty now: the consumer repairs the shared tail
    EXPECT_LE(rounds_until_delivering(ring, 5000), 2U);
    for (std::uint64_t v = 6000; v < 6032; ++v) {
      ASSERT_TRUE(push_u64(ring, v));
      EXPECT_EQ(drain(ring), std::vector<std::uint64_t>{v});
    }
    EXPECT_GE(ring.status().producer_resyncs, 1U);
  }
}

// A slot whose size field exceeds slot_bytes is skipped (never handed out, not even clamped)
// and counted, in the handle and in the segment; its neighbours arrive.
TEST(RingUntrustedTest, OversizeSlotIsSkippedAndCounted) {
  ShmName name;
  ShmRing ring = make_ring(name, 64, 8);
  for (std::uint64_t v = 0; v < 3; ++v) ASSERT_TRUE(push_u64(ring, v));
  {
    RawSegment raw(name.str());
    const std::uint32_t huge = 0xFFFFFFFFU;
    std::memcpy(raw.slot(1), &huge, sizeof huge);
  }
  EXPECT_EQ(drain(ring), (std::vector<std::uint64_t>{0, 2}));
  EXPECT_EQ(ring.corrupt_slots_seen(), 1U);
  EXPECT_EQ(ring.status().corrupt_slots, 1U);
}

// A head moved ahead within capacity exposes slots not written for those items (a previous lap
// or never): their sequence number does not match, so they are skipped and counted.
TEST(RingUntrustedTest, SlotOfAnotherLapIsSkipped) {
  ShmName name;
  ShmRing ring = make_ring(name, 64, 8);
  for (std::uint64_t v = 0; v < 8; ++v) ASSERT_TRUE(push_u64(ring, v));
  EXPECT_EQ(drain(ring).size(), 8U);
  ASSERT_TRUE(push_u64(ring, 8));
  {
    RawSegment raw(name.str());
    raw.header()->head.store(12);  // items 9..11 were never committed: their slots hold lap 1
  }
  EXPECT_EQ(drain(ring), std::vector<std::uint64_t>{8});
  EXPECT_EQ(ring.corrupt_slots_seen(), 3U);
  EXPECT_LE(rounds_until_delivering(ring, 100), 3U);
}

// A process private ring has no name: nothing in /dev/shm, nobody else can open it.
TEST(RingUntrustedTest, PrivateRingHasNoName) {
  auto ring = ShmRing::create_private("snapshots", 128, 4);
  ASSERT_TRUE(ring) << ring.error().message;
  EXPECT_NE(ring->name().find("private"), std::string::npos);
  EXPECT_TRUE(push_u64(*ring, 7));
  EXPECT_EQ(drain(*ring), std::vector<std::uint64_t>{7});
  EXPECT_FALSE(ring->retired());
  auto bad = ShmRing::create_private("x", 0, 4);
  EXPECT_FALSE(bad);
}

// Random bytes written into a live segment while a producer and a consumer (three processes)
// run: the consumer never receives a payload beyond the slot size, never stops, counts what it
// skipped, and once the writing stops the ring delivers intact items in order again.
TEST(RingUntrustedTest, RandomBytesIntoALiveSegment) {
  constexpr std::size_t kSlotBytes = 256;
  constexpr std::size_t kCapacity = 64;
  ShmName name;
  ShmRing consumer =
      ShmRing::create(name.str(), kSlotBytes, kCapacity, CreateOptions{.role = Role::kConsumer})
          .value();
  // Control words shared with the children (anonymous, inherited through fork).
  void* control_mem =
      ::mmap(nullptr, 4096, PROT_READ | PROT_WRITE, MAP_SHARED | MAP_ANONYMOUS, -1, 0);
  ASSERT_NE(control_mem, MAP_FAILED);
  auto* stop_producer = ::new (control_mem) std::atomic<std::uint32_t>{0};

  const pid_t producer = ::fork();
  if (producer == 0) {
    auto ring = ShmRing::attach(name.str(), Role::kProducer, kSlotBytes, kCapacity);
    if (!ring) ::_exit(2);
    std::vector<std::byte> buffer(kSlotBytes);
    std::uint64_t sequence = 0;
    while (stop_producer->load(std::memory_order_relaxed) == 0) {
      const std::size_t bytes = test::make_payload(sequence, kSlotBytes, buffer);
      if (ring->try_push({buffer.data(), bytes}, static_cast<MonoTimeNs>(sequence + 1))) {
        ++sequence;
      } else {
        ::usleep(50);  // full: let the consumer catch up
      }
    }
    ::_exit(0);
  }
  const pid_t attacker = ::fork();
  if (attacker == 0) {
    RawSegment raw(name.str());
    std::mt19937_64 random(12345);
    const std::size_t head_at = offsetof(detail::SegmentHeader, head);
    const std::size_t tail_at = offsetof(detail::SegmentHeader, tail);
    const std::size_t slots_at = sizeof(detail::SegmentHeader);
    for (int i = 0; i < 20000; ++i) {
      const std::uint64_t value = random();
      const std::uint64_t choice = random() % 10;
      std::size_t offset = 0;
      if (choice == 0) {
        offset = head_at;  // random indices, the damage that used to wedge the ring
      } else if (choice == 1) {
        offset = tail_at;
      } else if (choice < 4) {
        // Somewhere in the header groups after the identity (their live copies are private).
        offset = 128 + random() % (slots_at - 128 - 8);
      } else {
        offset = slots_at + random() % (raw.size() - slots_at - 8);
      }
      std::memcpy(raw.base() + offset, &value, sizeof value);
      if (i % 16 == 0) ::usleep(20);
    }
    ::_exit(0);
  }

  std::uint64_t handed = 0;
  std::uint64_t intact_in_a_row = 0;
  std::uint64_t last_sequence = 0;
  bool attacker_done = false;
  const MonoTimeNs give_up = test::now_ns() + 120'000'000'000;
  int attacker_status = 0;
  while (test::now_ns() < give_up) {
    consumer.consume_all([&](std::span<const std::byte> payload) {
      ASSERT_LE(payload.size(), kSlotBytes);
      ++handed;
      const test::Checked c = test::check_payload(payload, kSlotBytes);
      const bool good = c.length_ok && c.checksum_ok && c.sequence > last_sequence;
      if (good) last_sequence = c.sequence;
      if (attacker_done) intact_in_a_row = good ? intact_in_a_row + 1 : 0;
    });
    if (!attacker_done && ::waitpid(attacker, &attacker_status, WNOHANG) == attacker) {
      attacker_done = true;
    }
    if (attacker_done && intact_in_a_row >= 2000) break;
    ::usleep(10);
  }
  stop_producer->store(1);
  int producer_status = 0;
  ASSERT_EQ(::waitpid(producer, &producer_status, 0), producer);
  if (!attacker_done) {
    ::kill(attacker, SIGKILL);
    ::waitpid(attacker, &attacker_status, 0);
  }
  ::munmap(control_mem, 4096);
  EXPECT_TRUE(attacker_done);
  EXPECT_TRUE(WIFEXITED(producer_status) && WEXITSTATUS(producer_status) == 0);
  EXPECT_GE(intact_in_a_row, 2000U) << "the ring did not recover after the writes stopped";
  EXPECT_GT(handed, 0U);
  // The attack reached the indices: the consumer resynchronised (and skipped garbage slots).
  EXPECT_GT(consumer.index_resyncs_seen(), 0U);
  RecordProperty("resyncs", std::to_string(consumer.index_resyncs_seen()));
  RecordProperty("corrupt_slots", std::to_string(consumer.corrupt_slots_seen()));
  std::printf("handed %llu, resyncs %llu, corrupt slots %llu\n",
              static_cast<unsigned long long>(handed),
              static_cast<unsigned long long>(consumer.index_resyncs_seen()),
              static_cast<unsigned long long>(consumer.corrupt_slots_seen()));
}

}  // namespace
}  // namespace safetrack::ipc
