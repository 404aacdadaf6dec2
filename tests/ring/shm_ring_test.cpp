// Single-threaded and multi-process properties of ShmRing and RingStatusView: the API contract,
// every refusal with its error code, stale-segment replacement, role claims, full-ring policy.
#include "safetrack/ipc/shm_ring.hpp"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <fstream>
#include <new>
#include <stdexcept>
#include <string>
#include <vector>

#include "ring_test_util.hpp"
#include "safetrack/ipc/detail/process_identity.hpp"

// ---- allocation counter for the no-allocation test ----------------------------------------------
namespace {
std::atomic<std::uint64_t> g_allocations{0};
}  // namespace

// GCC pairs the replaced operator new with free() across inlining and warns (a false positive:
// both replacements below use malloc/free consistently).
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void* operator new(std::size_t bytes) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(bytes == 0 ? 1 : bytes)) {
    return p;
  }
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept {
  std::free(p);
}
void operator delete(void* p, std::size_t) noexcept {
  std::free(p);
}
#pragma GCC diagnostic pop

namespace safetrack::ipc {
namespace {

using test::ShmName;

std::span<const std::byte> bytes_of(const std::string& text) {
  return std::as_bytes(std::span<const char>(text.data(), text.size()));
}
std::string string_of(std::span<const std::byte> bytes) {
  return std::string(reinterpret_cast<const char*>(bytes.data()), bytes.size());
}

ShmRing make_ring(const ShmName& name, std::size_t slot_bytes, std::size_t capacity,
                  Role role = Role::kProducerConsumer) {
  CreateOptions options;
  options.role = role;
  auto ring = ShmRing::create(name.str(), slot_bytes, capacity, options);
  if (!ring) {
    ADD_FAILURE() << ring.error().message;
    std::abort();
  }
  return std::move(ring).value();
}

bool segment_exists(const ShmName& name) {
  const int fd = ::shm_open(name.c_str(), O_RDONLY, 0);
  if (fd >= 0) {
    ::close(fd);
    return true;
  }
  return false;
}

/// A writable raw mapping of a segment's header, for forging bad headers.
class RawHeader {
 public:
  explicit RawHeader(const ShmName& name) {
    fd_ = ::shm_open(name.c_str(), O_RDWR, 0);
    EXPECT_GE(fd_, 0);
    void* base =
        ::mmap(nullptr, sizeof(detail::SegmentHeader), PROT_READ | PROT_WRITE, MAP_SHARED, fd_, 0);
    EXPECT_NE(base, MAP_FAILED);
    header_ = static_cast<detail::SegmentHeader*>(base);
  }
  ~RawHeader() {
    ::munmap(header_, sizeof(detail::SegmentHeader));
    ::close(fd_);
  }
  RawHeader(const RawHeader&) = delete;
  RawHeader& operator=(const RawHeader&) = delete;
  detail::SegmentHeader* operator->() { return header_; }
  const unsigned char* bytes() const { return reinterpret_cast<const unsigned char*>(header_); }
  int fd() const { return fd_; }

 private:
  int fd_{-1};
  detail::SegmentHeader* header_{nullptr};
};

/// Makes a raw segment of `bytes` bytes filled with `fill`, as a crashed or foreign writer might.
void make_raw_segment(const ShmName& name, std::size_t bytes, unsigned char fill) {
  const int fd = ::shm_open(name.c_str(), O_RDWR | O_CREAT | O_EXCL, 0600);
  ASSERT_GE(fd, 0);
  ASSERT_EQ(::ftruncate(fd, static_cast<off_t>(bytes)), 0);
  if (bytes > 0) {
    std::vector<unsigned char> data(bytes, fill);
    ASSERT_EQ(::write(fd, data.data(), bytes), static_cast<ssize_t>(bytes));
  }
  ::close(fd);
}

/// A pid that certainly belonged to a process that has exited and been reaped.
pid_t dead_pid() {
  const pid_t child = ::fork();
  if (child == 0) {
    ::_exit(0);
  }
  int status = 0;
  ::waitpid(child, &status, 0);
  return child;
}

int wait_exit_code(pid_t child) {
  int status = 0;
  if (::waitpid(child, &status, 0) != child) {
    return -1;
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

// ---- layout --------------------------------------------------------------------------------

// The segment types are usable in shared memory: standard layout, lock-free atomics, and each
// side's index in its own 128-byte group.
TEST(ShmRingLayoutTest, HeaderIsShmSafeAndIndicesDoNotShareLines) {
  static_assert(std::is_standard_layout_v<detail::SegmentHeader>);
  static_assert(std::is_trivially_copyable_v<detail::SlotHeader>);
  static_assert(std::atomic<std::uint64_t>::is_always_lock_free);
  constexpr std::size_t head = offsetof(detail::SegmentHeader, head);
  constexpr std::size_t tail = offsetof(detail::SegmentHeader, tail);
  constexpr std::size_t prod_stats = offsetof(detail::SegmentHeader, dropped_full);
  constexpr std::size_t cons_stats = offsetof(detail::SegmentHeader, last_popped_ns);
  EXPECT_EQ(head / 128 + 1, tail / 128);
  EXPECT_NE(prod_stats / 128, head / 128);
  EXPECT_NE(cons_stats / 128, tail / 128);
  EXPECT_EQ(sizeof(detail::SegmentHeader) % 64, 0U);
  for (std::size_t slot : {1U, 8U, 48U, 49U, 1024U, 4000U}) {
    EXPECT_EQ(detail::slot_stride_for(slot) % 64, 0U) << slot;
    EXPECT_GE(detail::slot_stride_for(slot), slot + detail::kSlotHeaderBytes) << slot;
  }
}

// ---- basic contract --------------------------------------------------------------------------

// Items come out in order, byte-exact, with their stamps, including an empty payload.
TEST(ShmRingTest, PushPopRoundTripKeepsOrderBytesAndStamps) {
  ShmName name;
  ShmRing ring = make_ring(name, 64, 8);
  const std::vector<std::string> items = {"alpha", "", "a somewhat longer item of text", "z"};
  for (std::size_t i = 0; i < items.size(); ++i) {
    ASSERT_TRUE(ring.try_push(bytes_of(items[i]), static_cast<MonoTimeNs>(100 + i)));
  }
  EXPECT_EQ(ring.size_approx(), items.size());
  std::vector<std::string> got;
  std::vector<MonoTimeNs> stamps;
  const std::size_t n = ring.consume_all([&](std::span<const std::byte> p, MonoTimeNs stamp) {
    got.push_back(string_of(p));
    stamps.push_back(stamp);
  });
  EXPECT_EQ(n, items.size());
  EXPECT_EQ(got, items);
  EXPECT_EQ(stamps, (std::vector<MonoTimeNs>{100, 101, 102, 103}));
  EXPECT_EQ(ring.consume_all([](std::span<const std::byte>) {}), 0U);
}

// Indices wrap around the slot array correctly, also for the smallest capacities.
TEST(ShmRingTest, WrapsAroundManyTimes) {
  for (std::size_t capacity : {1U, 2U, 4U}) {
    ShmName name(std::to_string(capacity));
    ShmRing ring = make_ring(name, 16, capacity);
    std::uint64_t next_pop = 0;
    for (std::uint64_t i = 0; i < 10'000; ++i) {
      ASSERT_TRUE(ring.try_push(std::as_bytes(std::span(&i, 1)), 0));
      if (ring.size_approx() == capacity) {
        ASSERT_FALSE(ring.try_push(std::as_bytes(std::span(&i, 1)), 0));
        ring.consume_all([&](std::span<const std::byte> p) {
          std::uint64_t v;
          std::memcpy(&v, p.data(), sizeof(v));
          EXPECT_EQ(v, next_pop++);
        });
      }
    }
    EXPECT_EQ(ring.status().dropped_full, 10'000 / capacity);
  }
}

// consume_all stops at max_items, releases exactly what it handed out, and try_pop takes one.
TEST(ShmRingTest, ConsumeAllHonoursMaxItemsAndTryPopTakesOne) {
  ShmName name;
  ShmRing ring = make_ring(name, 16, 16);
  for (std::uint64_t i = 0; i < 10; ++i) {
    ASSERT_TRUE(ring.try_push(std::as_bytes(std::span(&i, 1)), static_cast<MonoTimeNs>(i)));
  }
  std::vector<std::uint64_t> got;
  const auto collect = [&](std::span<const std::byte> p) {
    std::uint64_t v;
    std::memcpy(&v, p.data(), sizeof(v));
    got.push_back(v);
  };
  EXPECT_EQ(ring.consume_all(collect, 3), 3U);
  EXPECT_EQ(ring.status().popped, 3U);
  EXPECT_TRUE(ring.try_pop(collect));
  EXPECT_EQ(ring.status().popped, 4U);
  EXPECT_EQ(ring.consume_all(collect, 0), 0U);
  EXPECT_EQ(ring.consume_all(collect), 6U);
  EXPECT_FALSE(ring.try_pop(collect));
  EXPECT_EQ(got, (std::vector<std::uint64_t>{0, 1, 2, 3, 4, 5, 6, 7, 8, 9}));
}

// A throwing consumer callback releases nothing, so the items are handed again.
TEST(ShmRingTest, ThrowingCallbackReleasesNothing) {
  ShmName name;
  ShmRing ring = make_ring(name, 16, 4);
  ASSERT_TRUE(ring.try_push({}, 1));
  ASSERT_TRUE(ring.try_push({}, 2));
  EXPECT_THROW(ring.consume_all([](std::span<const std::byte>, MonoTimeNs stamp) {
    if (stamp == 2) {
      throw std::runtime_error("boom");
    }
  }),
               std::runtime_error);
  EXPECT_EQ(ring.status().popped, 0U);
  EXPECT_EQ(ring.consume_all([](std::span<const std::byte>) {}), 2U);
}

// The zero-copy producer path: an aligned slot-sized span, publication only on commit, and
// misuse (commit without claim, oversize commit) that never publishes garbage.
TEST(ShmRingTest, ClaimCommitIsZeroCopyAndSafeAgainstMisuse) {
  ShmName name;
  ShmRing ring = make_ring(name, 100, 2);
  std::span<std::byte> slot = ring.try_claim();
  ASSERT_EQ(slot.size(), 100U);
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(slot.data()) % detail::kPayloadAlignBytes, 0U);
  std::memcpy(slot.data(), "hello", 5);
  EXPECT_EQ(ring.size_approx(), 0U) << "nothing visible before commit";
  ring.commit(5, 7);
  EXPECT_EQ(ring.size_approx(), 1U);

  ring.commit(3, 8);  // no outstanding claim: ignored
  EXPECT_EQ(ring.size_approx(), 1U);

  ASSERT_FALSE(ring.try_claim().empty());
  ring.commit(101, 9);  // larger than the slot: abandoned and counted
  EXPECT_EQ(ring.size_approx(), 1U);
  EXPECT_EQ(ring.status().dropped_oversize, 1U);

  ASSERT_FALSE(ring.try_claim().empty());
  ring.commit(0, 10);
  EXPECT_TRUE(ring.try_claim().empty()) << "full: empty span";
  EXPECT_EQ(ring.status().dropped_full, 1U);

  std::vector<std::string> got;
  ring.consume_all([&](std::span<const std::byte> p) { got.push_back(string_of(p)); });
  EXPECT_EQ(got, (std::vector<std::string>{"hello", ""}));
}

// A full ring never blocks the producer: every further push returns false at once and counts a
// drop; space freed by the consumer is usable again.
TEST(ShmRingTest, FullRingDropsAndCountsWithoutBlocking) {
  ShmName name;
  ShmRing ring = make_ring(name, 32, 4);
  const std::string item = "x";
  for (int i = 0; i < 4; ++i) {
    ASSERT_TRUE(ring.try_push(bytes_of(item), i));
  }
  const auto start = std::chrono::steady_clock::now();
  for (int i = 0; i < 100'000; ++i) {
    ASSERT_FALSE(ring.try_push(bytes_of(item), 99));
  }
  const auto elapsed = std::chrono::steady_clock::now() - start;
  EXPECT_LT(elapsed, std::chrono::seconds(2)) << "100k refused pushes must not wait";
  RingStatus status = ring.status();
  EXPECT_EQ(status.dropped_full, 100'000U);
  EXPECT_EQ(status.pushed, 4U);
  EXPECT_EQ(status.last_pushed_ns, 3) << "a dropped item does not count as pushed";
  EXPECT_TRUE(ring.try_pop([](std::span<const std::byte>) {}));
  EXPECT_TRUE(ring.try_push(bytes_of(item), 5));
  EXPECT_FALSE(ring.try_push(bytes_of(item), 6));
  EXPECT_EQ(ring.status().dropped_full, 100'001U);
}

// A payload larger than the slot is refused and counted apart from full-ring drops.
TEST(ShmRingTest, OversizePayloadIsRefusedAndCountedSeparately) {
  ShmName name;
  ShmRing ring = make_ring(name, 8, 4);
  std::array<std::byte, 9> big{};
  EXPECT_FALSE(ring.try_push(big, 1));
  EXPECT_TRUE(ring.try_push(std::span(big).first(8), 2));
  const RingStatus status = ring.status();
  EXPECT_EQ(status.dropped_oversize, 1U);
  EXPECT_EQ(status.dropped_full, 0U);
  EXPECT_EQ(status.pushed, 1U);
}

// status() reports indices, depth, stamps, heartbeat, geometry and who holds which role.
TEST(ShmRingTest, StatusReportsCountersStampsAndHolders) {
  ShmName name;
  ShmRing consumer = make_ring(name, 16, 8, Role::kConsumer);
  auto producer = ShmRing::attach(name.str(), Role::kProducer, 16, 8);
  ASSERT_TRUE(producer) << producer.error().message;
  ASSERT_TRUE(producer->try_push({}, 1000));
  ASSERT_TRUE(producer->try_push({}, 2000));
  producer->heartbeat(2500);
  ASSERT_TRUE(consumer.try_pop([](std::span<const std::byte>) {}));
  const RingStatus status = consumer.status();
  EXPECT_EQ(status.pushed, 2U);
  EXPECT_EQ(status.popped, 1U);
  EXPECT_EQ(status.depth, 1U);
  EXPECT_EQ(status.last_pushed_ns, 2000);
  EXPECT_EQ(status.last_popped_ns, 1000);
  EXPECT_EQ(status.producer_heartbeat_ns, 2500);
  EXPECT_EQ(status.slot_bytes, 16U);
  EXPECT_EQ(status.capacity, 8U);
  EXPECT_EQ(status.owner_pid, ::getpid());
  EXPECT_EQ(status.producer_pid, ::getpid());
  EXPECT_EQ(status.consumer_pid, ::getpid());
  EXPECT_GT(status.created_ns, 0);
  EXPECT_FALSE(status.retired);
  EXPECT_TRUE(consumer.owner_alive());
}

// Push, claim/commit, consume_all and try_pop never allocate.
TEST(ShmRingTest, HotPathDoesNotAllocate) {
  ShmName name;
  ShmRing ring = make_ring(name, 64, 16);
  std::array<std::byte, 64> payload{};
  std::size_t seen = 0;
  const std::uint64_t before = g_allocations.load();
  for (int round = 0; round < 1000; ++round) {
    (void)ring.try_push(payload, round);
    std::span<std::byte> slot = ring.try_claim();
    if (!slot.empty()) {
      ring.commit(slot.size(), round);
    }
    (void)ring.try_pop([&](std::span<const std::byte> p) { seen += p.size(); });
    ring.consume_all([&](std::span<const std::byte> p, MonoTimeNs) { seen += p.size(); });
  }
  EXPECT_EQ(g_allocations.load(), before);
  EXPECT_EQ(seen, 2000U * 64U);
}

// A handle without the producer (consumer) role cannot push (consume) and changes nothing.
TEST(ShmRingTest, WrongSideMethodsAreInert) {
  ShmName name;
  ShmRing consumer = make_ring(name, 16, 4, Role::kConsumer);
  std::array<std::byte, 32> big{};
  EXPECT_FALSE(consumer.try_push({}, 1));
  EXPECT_FALSE(consumer.try_push(big, 1));
  EXPECT_TRUE(consumer.try_claim().empty());
  consumer.commit(0, 1);
  consumer.heartbeat(5);
  auto producer = ShmRing::attach(name.str(), Role::kProducer, 16, 4);
  ASSERT_TRUE(producer) << producer.error().message;
  ASSERT_TRUE(producer->try_push({}, 1));
  EXPECT_EQ(producer->consume_all([](std::span<const std::byte>) {}), 0U);
  const RingStatus status = consumer.status();
  EXPECT_EQ(status.pushed, 1U);
  EXPECT_EQ(status.popped, 0U);
  EXPECT_EQ(status.dropped_full + status.dropped_oversize, 0U);
  EXPECT_EQ(status.producer_heartbeat_ns, 0);
}

// Moving transfers the segment; the moved-from handle is inert; the name lives exactly as long
// as the creator's (last) handle.
TEST(ShmRingTest, MoveTransfersOwnershipAndCreatorUnlinks) {
  ShmName name;
  {
    ShmRing first = make_ring(name, 16, 4);
    ShmRing second(std::move(first));
    EXPECT_FALSE(first.try_push({}, 1));  // NOLINT(bugprone-use-after-move): inert by contract
    EXPECT_TRUE(second.try_push({}, 1));
    ShmName other("other");
    ShmRing third = make_ring(other, 16, 4);
    third = std::move(second);  // drops `other`'s segment, takes ours
    EXPECT_FALSE(segment_exists(other));
    EXPECT_TRUE(segment_exists(name));
    EXPECT_EQ(third.size_approx(), 1U);
    EXPECT_TRUE(third.is_owner());
  }
  EXPECT_FALSE(segment_exists(name));
}

// Attachers only unmap; the owner's destruction retires the segment so attachers know to
// re-attach, and later attaches find nothing.
TEST(ShmRingTest, AttacherDoesNotUnlinkAndOwnerRetires) {
  ShmName name;
  auto owner = std::make_unique<ShmRing>(make_ring(name, 16, 4, Role::kConsumer));
  auto producer = ShmRing::attach(name.str(), Role::kProducer, 16, 4);
  ASSERT_TRUE(producer) << producer.error().message;
  {
    auto again = ShmRing::attach(name.str(), Role::kConsumer, 16, 4);
    EXPECT_FALSE(again) << "consumer role is the owner's";
    EXPECT_EQ(again.error().code, RingErrc::kRoleTaken);
  }
  { auto view = RingStatusView::attach_readonly(name.str()); }
  EXPECT_TRUE(segment_exists(name));
  EXPECT_FALSE(producer->retired());
  owner.reset();
  EXPECT_TRUE(producer->retired());
  EXPECT_FALSE(segment_exists(name));
  auto late = ShmRing::attach(name.str(), Role::kProducer, 16, 4);
  ASSERT_FALSE(late);
  EXPECT_EQ(late.error().code, RingErrc::kNotFound);
}

// With unlink_on_destroy = false the segment and its counters outlive the creator.
TEST(ShmRingTest, SegmentSurvivesWhenUnlinkDisabled) {
  ShmName name;
  {
    CreateOptions options;
    options.role = Role::kProducerConsumer;
    options.unlink_on_destroy = false;
    auto ring = ShmRing::create(name.str(), 16, 4, options);
    ASSERT_TRUE(ring) << ring.error().message;
    ASSERT_TRUE(ring->try_push({}, 42));
  }
  auto view = RingStatusView::attach_readonly(name.str());
  ASSERT_TRUE(view) << view.error().message;
  EXPECT_EQ(view->status().pushed, 1U);
  EXPECT_EQ(view->status().last_pushed_ns, 42);
  EXPECT_FALSE(view->status().retired);
  EXPECT_EQ(view->status().owner_pid, ::getpid());
}

// Only one live producer at a time: a second attach is refused naming the holder, and the role
// is free again once the first producer detaches.
TEST(ShmRingTest, SecondLiveProducerIsRefused) {
  ShmName name;
  ShmRing owner = make_ring(name, 16, 4, Role::kConsumer);
  auto first = ShmRing::attach(name.str(), Role::kProducer, 16, 4);
  ASSERT_TRUE(first) << first.error().message;
  auto second = ShmRing::attach(name.str(), Role::kProducer, 16, 4);
  ASSERT_FALSE(second);
  EXPECT_EQ(second.error().code, RingErrc::kRoleTaken);
  EXPECT_NE(second.error().message.find("producer"), std::string::npos);
  EXPECT_NE(second.error().message.find(std::to_string(::getpid())), std::string::npos);
  { ShmRing gone = std::move(first).value(); }
  auto third = ShmRing::attach(name.str(), Role::kProducer, 16, 4);
  EXPECT_TRUE(third) << third.error().message;
}

// A producer that died without detaching leaves a claim that the next producer takes over; it
// resumes at the dead producer's index, so committed items are not lost.
TEST(ShmRingTest, DeadProducersClaimIsTakenOver) {
  ShmName name;
  ShmRing owner = make_ring(name, 16, 8, Role::kConsumer);
  const pid_t child = ::fork();
  if (child == 0) {
    auto producer = ShmRing::attach(name.str(), Role::kProducer, 16, 8);
    if (!producer || !producer->try_push({}, 1) || !producer->try_push({}, 2)) {
      ::_exit(1);
    }
    ::_exit(0);  // no destructor: the claim stays behind
  }
  ASSERT_EQ(wait_exit_code(child), 0);
  EXPECT_EQ(owner.status().producer_pid, child);
  auto producer = ShmRing::attach(name.str(), Role::kProducer, 16, 8);
  ASSERT_TRUE(producer) << producer.error().message;
  ASSERT_TRUE(producer->try_push({}, 3));
  std::vector<MonoTimeNs> stamps;
  owner.consume_all([&](std::span<const std::byte>, MonoTimeNs s) { stamps.push_back(s); });
  EXPECT_EQ(stamps, (std::vector<MonoTimeNs>{1, 2, 3}));
}

// ---- refusals ----------------------------------------------------------------------------------

struct BadName {
  const char* label;
  std::string name;
};
void PrintTo(const BadName& bad, std::ostream* out) {
  *out << bad.label;
}

class BadNameTest : public ::testing::TestWithParam<BadName> {};

// Names that shm_open would misread or reject are refused up front, by create, attach and the
// read-only view, each with kInvalidName and a message about the name.
TEST_P(BadNameTest, IsRefusedEverywhere) {
  const std::string& bad = GetParam().name;
  auto created = ShmRing::create(bad, 16, 4);
  ASSERT_FALSE(created);
  EXPECT_EQ(created.error().code, RingErrc::kInvalidName);
  EXPECT_NE(created.error().message.find("name"), std::string::npos) << created.error().message;
  auto attached = ShmRing::attach(bad, Role::kProducer, 16, 4);
  ASSERT_FALSE(attached);
  EXPECT_EQ(attached.error().code, RingErrc::kInvalidName);
  auto view = RingStatusView::attach_readonly(bad);
  ASSERT_FALSE(view);
  EXPECT_EQ(view.error().code, RingErrc::kInvalidName);
}

INSTANTIATE_TEST_SUITE_P(
    Names, BadNameTest,
    ::testing::Values(BadName{"Empty", ""}, BadName{"SlashOnly", "/"},
                      BadName{"NoLeadingSlash", "noslash"}, BadName{"InnerSlash", "/a/b"},
                      BadName{"TrailingSlash", "/trailing/"}, BadName{"Dot", "/."},
                      BadName{"DotDot", "/.."}, BadName{"TooLong", "/" + std::string(255, 'n')},
                      BadName{"NulByte", std::string("/nul\0byte", 9)}),
    [](const ::testing::TestParamInfo<BadName>& info) { return std::string(info.param.label); });

// Geometry that cannot make a ring is refused with the matching code.
TEST(ShmRingErrorTest, InvalidGeometryIsRefused) {
  ShmName name;
  struct Case {
    std::size_t slot_bytes;
    std::size_t capacity;
    RingErrc code;
    const char* words;
  };
  const Case cases[] = {
      {0, 4, RingErrc::kInvalidSlotSize, "slot size"},
      {(1U << 24) + 1, 4, RingErrc::kInvalidSlotSize, "slot size"},
      {16, 0, RingErrc::kInvalidCapacity, "power of two"},
      {16, 1000, RingErrc::kInvalidCapacity, "power of two"},
      {16, 1U << 21, RingErrc::kInvalidCapacity, "limit"},
      {1U << 24, 1024, RingErrc::kInvalidCapacity, "limit"},
  };
  for (const Case& c : cases) {
    auto created = ShmRing::create(name.str(), c.slot_bytes, c.capacity);
    ASSERT_FALSE(created) << c.slot_bytes << " x " << c.capacity;
    EXPECT_EQ(created.error().code, c.code) << created.error().message;
    EXPECT_NE(created.error().message.find(c.words), std::string::npos) << created.error().message;
    auto attached = ShmRing::attach(name.str(), Role::kProducer, c.slot_bytes, c.capacity);
    ASSERT_FALSE(attached);
    EXPECT_EQ(attached.error().code, c.code) << attached.error().message;
  }
  EXPECT_FALSE(segment_exists(name));
}

// Attaching to a name nobody created says so.
TEST(ShmRingErrorTest, AttachToMissingSegmentIsNotFound) {
  ShmName name;
  auto attached = ShmRing::attach(name.str(), Role::kProducer, 16, 4);
  ASSERT_FALSE(attached);
  EXPECT_EQ(attached.error().code, RingErrc::kNotFound);
  EXPECT_NE(attached.error().message.find(name.str()), std::string::npos);
  auto view = RingStatusView::attach_readonly(name.str());
  ASSERT_FALSE(view);
  EXPECT_EQ(view.error().code, RingErrc::kNotFound);
}

struct HeaderDamage {
  const char* label;
  void (*damage)(RawHeader&);
  RingErrc code;
  const char* words;  ///< must appear in the message
};

void PrintTo(const HeaderDamage& damage, std::ostream* out) {
  *out << damage.label;
}

class BadHeaderTest : public ::testing::TestWithParam<HeaderDamage> {};

// Each kind of header damage is refused by attach and by the read-only view with its own code and
// a message that names the problem.
TEST_P(BadHeaderTest, IsRefusedByAttachAndView) {
  const HeaderDamage& damage = GetParam();
  ShmName name;
  ShmRing owner = make_ring(name, 256, 64, Role::kConsumer);
  {
    RawHeader raw(name);
    damage.damage(raw);
  }
  auto attached = ShmRing::attach(name.str(), Role::kProducer, 256, 64);
  ASSERT_FALSE(attached);
  EXPECT_EQ(attached.error().code, damage.code) << attached.error().message;
  EXPECT_NE(attached.error().message.find(damage.words), std::string::npos)
      << attached.error().message;
  EXPECT_NE(attached.error().message.find(name.str()), std::string::npos);
  auto view = RingStatusView::attach_readonly(name.str());
  ASSERT_FALSE(view);
  EXPECT_EQ(view.error().code, damage.code) << view.error().message;
}

INSTANTIATE_TEST_SUITE_P(
    Damage, BadHeaderTest,
    ::testing::Values(HeaderDamage{"WrongMagic", [](RawHeader& h) { h->magic.store(0xDEADBEEF); },
                                   RingErrc::kBadMagic, "magic"},
                      HeaderDamage{"WrongVersion", [](RawHeader& h) { h->layout_version = 99; },
                                   RingErrc::kBadVersion, "version"},
                      HeaderDamage{"NonPowerOfTwoCapacity", [](RawHeader& h) { h->capacity = 60; },
                                   RingErrc::kInvalidCapacity, "power of two"},
                      HeaderDamage{"ZeroSlotSize", [](RawHeader& h) { h->slot_bytes = 0; },
                                   RingErrc::kInvalidSlotSize, "slot size"},
                      HeaderDamage{"InconsistentStride", [](RawHeader& h) { h->slot_stride = 8; },
                                   RingErrc::kCorruptHeader, "stride"},
                      HeaderDamage{
                          "TruncatedBody",
                          [](RawHeader& h) {
                            ASSERT_EQ(
                                ::ftruncate(h.fd(), static_cast<off_t>(h->segment_bytes - 64)), 0);
                          },
                          RingErrc::kTruncated, "truncated"},
                      HeaderDamage{"TruncatedBelowHeader",
                                   [](RawHeader& h) { ASSERT_EQ(::ftruncate(h.fd(), 100), 0); },
                                   RingErrc::kTruncated, "truncated"}),
    [](const ::testing::TestParamInfo<HeaderDamage>& info) { return info.param.label; });

// A sound segment whose geometry differs from the caller's expectation is refused, naming both
// values.
TEST(ShmRingErrorTest, WrongSlotSizeOrCapacityIsRefused) {
  ShmName name;
  ShmRing owner = make_ring(name, 256, 64, Role::kConsumer);
  auto slot = ShmRing::attach(name.str(), Role::kProducer, 512, 64);
  ASSERT_FALSE(slot);
  EXPECT_EQ(slot.error().code, RingErrc::kSlotSizeMismatch);
  EXPECT_NE(slot.error().message.find("slot size"), std::string::npos);
  EXPECT_NE(slot.error().message.find("256"), std::string::npos);
  EXPECT_NE(slot.error().message.find("512"), std::string::npos);
  auto capacity = ShmRing::attach(name.str(), Role::kProducer, 256, 128);
  ASSERT_FALSE(capacity);
  EXPECT_EQ(capacity.error().code, RingErrc::kCapacityMismatch);
  EXPECT_NE(capacity.error().message.find("capacity"), std::string::npos);
  EXPECT_NE(capacity.error().message.find("128"), std::string::npos);
  auto right = ShmRing::attach(name.str(), Role::kProducer, 256, 64);
  EXPECT_TRUE(right) << right.error().message;
}

// A raw segment shorter than a header is refused as truncated.
TEST(ShmRingErrorTest, TinyForeignSegmentIsTruncated) {
  ShmName name;
  make_raw_segment(name, 10, 0xAB);
  auto attached = ShmRing::attach(name.str(), Role::kProducer, 16, 4);
  ASSERT_FALSE(attached);
  EXPECT_EQ(attached.error().code, RingErrc::kTruncated);
  EXPECT_NE(attached.error().message.find("truncated"), std::string::npos);
}

// ---- stale segments ----------------------------------------------------------------------------

// A segment left behind by a crashed owner (it exited without unlinking) is replaced, and create
// says so and why.
TEST(ShmRingStaleTest, SegmentOfDeadOwnerIsReplaced) {
  ShmName name;
  const pid_t child = ::fork();
  if (child == 0) {
    CreateOptions options;
    options.role = Role::kProducerConsumer;
    auto ring = ShmRing::create(name.str(), 64, 16, options);
    if (!ring || !ring->try_push({}, 1)) {
      ::_exit(1);
    }
    ::_exit(0);  // crash-like exit: no destructor, the segment stays
  }
  ASSERT_EQ(wait_exit_code(child), 0);
  ASSERT_TRUE(segment_exists(name));
  auto ring = ShmRing::create(name.str(), 64, 16);
  ASSERT_TRUE(ring) << ring.error().message;
  EXPECT_TRUE(ring->replaced_stale());
  EXPECT_NE(ring->stale_reason().find(std::to_string(child)), std::string::npos)
      << ring->stale_reason();
  EXPECT_NE(ring->stale_reason().find("dead"), std::string::npos);
  EXPECT_EQ(ring->status().pushed, 0U) << "a fresh segment, not the old one";
  EXPECT_EQ(ring->status().owner_pid, ::getpid());
}

// An owner that has exited but is not yet reaped (a zombie) counts as dead.
TEST(ShmRingStaleTest, ZombieOwnerCountsAsDead) {
  ShmName name;
  int ready[2];
  ASSERT_EQ(::pipe(ready), 0);
  const pid_t child = ::fork();
  if (child == 0) {
    auto ring = ShmRing::create(name.str(), 64, 16);
    const char ok = ring ? 'y' : 'n';
    (void)!::write(ready[1], &ok, 1);
    ::_exit(0);
  }
  char ok = 0;
  ASSERT_EQ(::read(ready[0], &ok, 1), 1);
  ASSERT_EQ(ok, 'y');
  // Wait until the child is a zombie, without reaping it.
  for (int i = 0; i < 2000; ++i) {
    const auto stat = detail::read_proc_stat(child);
    if (stat && stat->state == 'Z') {
      break;
    }
    ::usleep(1000);
  }
  auto ring = ShmRing::create(name.str(), 64, 16);
  EXPECT_TRUE(ring) << ring.error().message;
  EXPECT_TRUE(ring && ring->replaced_stale());
  EXPECT_EQ(wait_exit_code(child), 0);
  ::close(ready[0]);
  ::close(ready[1]);
}

// A header naming a pid that has been reaped is stale; the old owner handle's destructor must
// then not unlink the replacement (it checks the file identity first), and peers attached to the
// old segment see it retired.
TEST(ShmRingStaleTest, ForgedDeadOwnerIsReplacedAndOldHandlesBehave) {
  ShmName name;
  auto old_owner = std::make_unique<ShmRing>(make_ring(name, 64, 16, Role::kConsumer));
  auto old_producer = ShmRing::attach(name.str(), Role::kProducer, 64, 16);
  ASSERT_TRUE(old_producer) << old_producer.error().message;
  const pid_t dead = dead_pid();
  {
    RawHeader raw(name);
    raw->owner_pid = dead;
  }
  auto ring = ShmRing::create(name.str(), 64, 16);
  ASSERT_TRUE(ring) << ring.error().message;
  EXPECT_TRUE(ring->replaced_stale());
  EXPECT_NE(ring->stale_reason().find(std::to_string(dead)), std::string::npos);
  EXPECT_TRUE(old_producer->retired());
  EXPECT_FALSE(ring->retired());
  old_owner.reset();
  EXPECT_TRUE(segment_exists(name)) << "old owner unlinked its successor";
  auto fresh = ShmRing::attach(name.str(), Role::kProducer, 64, 16);
  EXPECT_TRUE(fresh) << fresh.error().message;
}

// A live pid with another start time is a reused pid: the segment is stale.
TEST(ShmRingStaleTest, ReusedPidIsDetectedByStartTime) {
  ShmName name;
  auto old_owner = std::make_unique<ShmRing>(make_ring(name, 64, 16, Role::kConsumer));
  {
    RawHeader raw(name);
    raw->owner_start_time += 12345;  // same (live) pid, other start time
  }
  auto ring = ShmRing::create(name.str(), 64, 16);
  ASSERT_TRUE(ring) << ring.error().message;
  EXPECT_TRUE(ring->replaced_stale());
  EXPECT_NE(ring->stale_reason().find("start time"), std::string::npos) << ring->stale_reason();
}

// Garbage and empty segments of our name are stale too.
TEST(ShmRingStaleTest, GarbageOrEmptySegmentIsReplaced) {
  for (std::size_t bytes : {std::size_t{0}, std::size_t{10}, std::size_t{4096}}) {
    ShmName name(std::to_string(bytes));
    make_raw_segment(name, bytes, 0x5A);
    auto ring = ShmRing::create(name.str(), 64, 16);
    ASSERT_TRUE(ring) << ring.error().message;
    EXPECT_TRUE(ring->replaced_stale());
    EXPECT_FALSE(ring->stale_reason().empty());
  }
}

// A segment whose owner lives is never replaced: create refuses and names the owner's pid, both
// for a second create in the owner's process and from another process.
TEST(ShmRingStaleTest, LiveOwnerIsRefused) {
  ShmName name;
  {
    ShmRing owner = make_ring(name, 64, 16);
    auto again = ShmRing::create(name.str(), 64, 16);
    ASSERT_FALSE(again);
    EXPECT_EQ(again.error().code, RingErrc::kOwnerAlive);
    EXPECT_NE(again.error().message.find("pid " + std::to_string(::getpid())), std::string::npos)
        << again.error().message;
  }
  int to_child[2];
  int to_parent[2];
  ASSERT_EQ(::pipe(to_child), 0);
  ASSERT_EQ(::pipe(to_parent), 0);
  const pid_t child = ::fork();
  if (child == 0) {
    auto ring = ShmRing::create(name.str(), 64, 16);
    const char ok = ring ? 'y' : 'n';
    (void)!::write(to_parent[1], &ok, 1);
    char go = 0;
    (void)!::read(to_child[0], &go, 1);  // live until the parent is done
    ::_exit(0);
  }
  char ok = 0;
  ASSERT_EQ(::read(to_parent[0], &ok, 1), 1);
  ASSERT_EQ(ok, 'y');
  auto refused = ShmRing::create(name.str(), 64, 16);
  EXPECT_FALSE(refused);
  if (!refused) {
    EXPECT_EQ(refused.error().code, RingErrc::kOwnerAlive);
    EXPECT_NE(refused.error().message.find("pid " + std::to_string(child)), std::string::npos)
        << refused.error().message;
  }
  (void)!::write(to_child[1], "g", 1);
  EXPECT_EQ(wait_exit_code(child), 0);
  for (int fd : {to_child[0], to_child[1], to_parent[0], to_parent[1]}) {
    ::close(fd);
  }
}

// ---- across processes
// ----------------------------------------------------------------------------

// A forked child attaches by name as producer and pushes N checksummed variable-length items; the
// parent consumes and checks order and integrity; a third process reads the counters through the
// read-only view.
TEST(ShmRingProcessTest, ForkedProducerParentConsumerAndReadOnlyMonitor) {
  constexpr std::size_t kSlotBytes = 512;
  constexpr std::size_t kCapacity = 64;
  const std::uint64_t items = test::stress_items(10'000'000) / 50;  // 200k by default
  ShmName name;
  ShmRing consumer = make_ring(name, kSlotBytes, kCapacity, Role::kConsumer);

  const pid_t producer_pid = ::fork();
  if (producer_pid == 0) {
    int code = 0;
    {
      auto producer = ShmRing::attach(name.str(), Role::kProducer, kSlotBytes, kCapacity);
      if (!producer) {
        ::_exit(10);
      }
      std::array<std::byte, kSlotBytes> buffer{};
      test::Backoff backoff;
      for (std::uint64_t seq = 0; seq < items; ++seq) {
        const std::size_t bytes = test::make_payload(seq, kSlotBytes, buffer);
        while (!producer->try_push(std::span(buffer).first(bytes), static_cast<MonoTimeNs>(seq))) {
          backoff.pause();
          if (producer->retired()) {
            code = 11;
            break;
          }
        }
        producer->heartbeat(test::now_ns());
      }
    }  // detaches (releases the producer claim)
    ::_exit(code);
  }

  std::uint64_t expected = 0;
  std::uint64_t bad = 0;
  test::Backoff backoff;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (expected < items && bad == 0 && std::chrono::steady_clock::now() < deadline) {
    const std::size_t n = consumer.consume_all([&](std::span<const std::byte> p, MonoTimeNs stamp) {
      const test::Checked c = test::check_payload(p, kSlotBytes);
      if (c.sequence != expected || !c.length_ok || !c.checksum_ok ||
          stamp != static_cast<MonoTimeNs>(expected)) {
        ++bad;
      }
      ++expected;
    });
    if (n == 0) {
      backoff.pause();
    }
  }
  EXPECT_EQ(bad, 0U);
  EXPECT_EQ(expected, items);
  EXPECT_EQ(wait_exit_code(producer_pid), 0);

  const pid_t monitor_pid = ::fork();
  if (monitor_pid == 0) {
    auto view = RingStatusView::attach_readonly(name.str());
    if (!view) {
      ::_exit(20);
    }
    const RingStatus s = view->status();
    if (s.pushed != items) ::_exit(21);
    if (s.popped != items) ::_exit(22);
    if (s.depth != 0) ::_exit(23);
    if (s.owner_pid != ::getppid()) ::_exit(24);
    if (s.producer_pid != 0) ::_exit(25);  // the producer detached cleanly
    if (s.consumer_pid != ::getppid()) ::_exit(26);
    if (s.last_pushed_ns != static_cast<MonoTimeNs>(items - 1)) ::_exit(27);
    if (s.last_popped_ns != static_cast<MonoTimeNs>(items - 1)) ::_exit(28);
    if (s.producer_heartbeat_ns <= 0) ::_exit(29);
    if (!view->owner_alive()) ::_exit(30);
    ::_exit(0);
  }
  EXPECT_EQ(wait_exit_code(monitor_pid), 0);
}

// The status view maps the segment read-only (so it cannot write by construction) and reading
// it leaves every header byte unchanged.
TEST(ShmRingProcessTest, StatusViewIsReadOnly) {
  ShmName name;
  ShmRing ring = make_ring(name, 64, 16);
  ASSERT_TRUE(ring.try_push({}, 5));
  RawHeader raw(name);
  std::array<unsigned char, sizeof(detail::SegmentHeader)> before{};
  std::memcpy(before.data(), raw.bytes(), before.size());
  auto view = RingStatusView::attach_readonly(name.str());
  ASSERT_TRUE(view) << view.error().message;
  for (int i = 0; i < 100; ++i) {
    EXPECT_EQ(view->status().pushed, 1U);
    (void)view->owner_alive();
  }
  std::array<unsigned char, sizeof(detail::SegmentHeader)> after{};
  std::memcpy(after.data(), raw.bytes(), after.size());
  EXPECT_EQ(before, after);

  // /proc/self/maps shows a mapping of the segment without write permission.
  std::ifstream maps("/proc/self/maps");
  std::string line;
  bool read_only_mapping = false;
  while (std::getline(maps, line)) {
    if (line.find("/dev/shm" + name.str()) != std::string::npos &&
        line.find(" r--s ") != std::string::npos) {
      read_only_mapping = true;
    }
  }
  EXPECT_TRUE(read_only_mapping);
}

// Error codes have readable names for logs.
TEST(ShmRingErrorTest, ErrorCodesHaveNames) {
  EXPECT_EQ(to_string(RingErrc::kBadMagic), "bad magic");
  EXPECT_EQ(to_string(RingErrc::kOwnerAlive), "owner alive");
  EXPECT_EQ(to_string(RingErrc::kTruncated), "truncated segment");
}

}  // namespace
}  // namespace safetrack::ipc
