// Who may write a ring segment, and whose segment may block a start: the producer creates its
// segment with mode 0640 (group `safetrack` when it exists), a consumer refuses a segment of
// another user or one writable by group/others, and create replaces what is not trustworthy
// (another user's file it may remove, its own file others may write, a header claiming a live
// pid that does not beat) or says clearly why it cannot.
#include <fcntl.h>
#include <grp.h>
#include <gtest/gtest.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstring>
#include <string>

#include "ring_test_util.hpp"
#include "safetrack/ipc/detail/process_identity.hpp"
#include "safetrack/ipc/shm_ring.hpp"

namespace safetrack::ipc {
namespace {

using test::ShmName;

constexpr uid_t kNobody = 65534;

struct stat stat_of(const ShmName& name) {
  struct stat file {};
  const int fd = ::shm_open(name.c_str(), O_RDONLY, 0);
  EXPECT_GE(fd, 0);
  EXPECT_EQ(::fstat(fd, &file), 0);
  ::close(fd);
  return file;
}

void chmod_segment(const ShmName& name, mode_t mode) {
  const int fd = ::shm_open(name.c_str(), O_RDWR, 0);
  ASSERT_GE(fd, 0);
  ASSERT_EQ(::fchmod(fd, mode), 0);
  ::close(fd);
}

/// A segment left by a crashed owner (a child that exits without unlinking), then its header
/// rewritten by `forge`.
template <class Forge>
void leave_forged_segment(const ShmName& name, Forge forge) {
  const pid_t child = ::fork();
  if (child == 0) {
    auto ring = ShmRing::create(name.str(), 64, 16);
    ::_exit(ring ? 0 : 1);
  }
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  const int fd = ::shm_open(name.c_str(), O_RDWR, 0);
  ASSERT_GE(fd, 0);
  void* base =
      ::mmap(nullptr, sizeof(detail::SegmentHeader), PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
  ASSERT_NE(base, MAP_FAILED);
  forge(*static_cast<detail::SegmentHeader*>(base));
  ::munmap(base, sizeof(detail::SegmentHeader));
  ::close(fd);
}

std::uint64_t start_time_of_pid1() {
  const auto stat = detail::read_proc_stat(1);
  return stat ? stat->start_time : 0;
}

// The new segment's mode is exactly 0640 whatever the umask, and its group is `safetrack` when
// that group exists, else the creator's; access_note says which.
TEST(RingSegmentAccessTest, NewSegmentIs0640WithTheSafetrackGroupOrTheCreators) {
  ShmName name;
  const mode_t old_umask = ::umask(077);
  auto ring = ShmRing::create(name.str(), 64, 16);
  ::umask(old_umask);
  ASSERT_TRUE(ring) << ring.error().message;
  const struct stat file = stat_of(name);
  EXPECT_EQ(file.st_mode & 07777, 0640U);
  if (const group* safetrack = ::getgrnam("safetrack")) {
    EXPECT_EQ(file.st_gid, safetrack->gr_gid) << ring->access_note();
  } else {
    EXPECT_EQ(file.st_gid, ::getegid());
    EXPECT_NE(ring->access_note().find("no group 'safetrack'"), std::string::npos)
        << ring->access_note();
  }
  EXPECT_NE(ring->access_note().find("0640"), std::string::npos);
}

// A group that exists and that this process may give (its own) is given and named.
TEST(RingSegmentAccessTest, ExistingGroupIsGiven) {
  const group* own = ::getgrgid(::getegid());
  ASSERT_NE(own, nullptr);
  ShmName name;
  CreateOptions options;
  options.group = own->gr_name;
  auto ring = ShmRing::create(name.str(), 64, 16, options);
  ASSERT_TRUE(ring) << ring.error().message;
  EXPECT_EQ(stat_of(name).st_gid, own->gr_gid);
  EXPECT_NE(ring->access_note().find("group '" + std::string(own->gr_name) + "'"),
            std::string::npos)
      << ring->access_note();
}

// Asking create for a mode that lets others write is refused: no consumer would accept it.
TEST(RingSegmentAccessTest, CreateRefusesAWritableForOthersMode) {
  ShmName name;
  CreateOptions options;
  options.mode = 0666;
  auto ring = ShmRing::create(name.str(), 64, 16, options);
  ASSERT_FALSE(ring);
  EXPECT_EQ(ring.error().code, RingErrc::kUnsafePermissions);
  EXPECT_NE(ring.error().message.find("0666"), std::string::npos) << ring.error().message;
}

// The consumer refuses a segment that group or others may write, naming the path and the mode.
TEST(RingSegmentAccessTest, AttachRefusesGroupOrOtherWritableSegment) {
  for (const mode_t mode : {mode_t{0660}, mode_t{0642}}) {
    ShmName name(std::to_string(mode));
    auto owner = ShmRing::create(name.str(), 64, 16, CreateOptions{.role = Role::kProducer});
    ASSERT_TRUE(owner) << owner.error().message;
    chmod_segment(name, mode);
    auto consumer = ShmRing::attach(name.str(), Role::kConsumer, 64, 16);
    ASSERT_FALSE(consumer);
    EXPECT_EQ(consumer.error().code, RingErrc::kUnsafePermissions);
    EXPECT_NE(consumer.error().message.find("/dev/shm" + name.str()), std::string::npos)
        << consumer.error().message;
    chmod_segment(name, 0640);
    EXPECT_TRUE(ShmRing::attach(name.str(), Role::kConsumer, 64, 16));
  }
}

// The consumer refuses a segment of another user than the expected one (its own by default).
TEST(RingSegmentAccessTest, AttachRefusesAForeignOwner) {
  ShmName name;
  auto owner = ShmRing::create(name.str(), 64, 16, CreateOptions{.role = Role::kProducer});
  ASSERT_TRUE(owner) << owner.error().message;
  AttachOptions expect_other;
  expect_other.expected_uid = ::geteuid() + 1;
  auto refused = ShmRing::attach(name.str(), Role::kConsumer, 64, 16, expect_other);
  ASSERT_FALSE(refused);
  EXPECT_EQ(refused.error().code, RingErrc::kForeignOwner);
  EXPECT_NE(refused.error().message.find("uid " + std::to_string(::geteuid())), std::string::npos)
      << refused.error().message;
  if (::geteuid() == 0) {
    // A file that really belongs to someone else, refused with the default expectation.
    const int fd = ::shm_open(name.c_str(), O_RDWR, 0);
    ASSERT_GE(fd, 0);
    ASSERT_EQ(::fchown(fd, kNobody, static_cast<gid_t>(-1)), 0);
    ::close(fd);
    auto foreign = ShmRing::attach(name.str(), Role::kConsumer, 64, 16);
    ASSERT_FALSE(foreign);
    EXPECT_EQ(foreign.error().code, RingErrc::kForeignOwner);
    EXPECT_NE(foreign.error().message.find("uid 65534"), std::string::npos)
        << foreign.error().message;
  }
}

// Another user's file squatting our name: removed and replaced when we may remove it (root); a
// clear error naming the path when we may not (an unprivileged producer, sticky /dev/shm).
TEST(RingSegmentAccessTest, SquattedNameIsReplacedOrNamedInTheError) {
  if (::geteuid() != 0) GTEST_SKIP() << "needs root to play two users";
  {
    ShmName name("removable");
    const int fd = ::shm_open(name.c_str(), O_RDWR | O_CREAT | O_EXCL, 0644);
    ASSERT_GE(fd, 0);
    ASSERT_EQ(::fchown(fd, kNobody, kNobody), 0);
    ::close(fd);
    auto ring = ShmRing::create(name.str(), 64, 16);
    ASSERT_TRUE(ring) << ring.error().message;
    EXPECT_TRUE(ring->replaced_stale());
    EXPECT_NE(ring->stale_reason().find("uid 65534"), std::string::npos) << ring->stale_reason();
    EXPECT_EQ(stat_of(name).st_uid, 0U);
  }
  ShmName name("squatted");
  const int fd = ::shm_open(name.c_str(), O_RDWR | O_CREAT | O_EXCL, 0644);  // root's file
  ASSERT_GE(fd, 0);
  ::close(fd);
  int pipe_fds[2];
  ASSERT_EQ(::pipe(pipe_fds), 0);
  const pid_t child = ::fork();
  if (child == 0) {
    if (::setgid(kNobody) != 0 || ::setuid(kNobody) != 0) ::_exit(3);
    auto ring = ShmRing::create(name.str(), 64, 16);
    if (ring) ::_exit(1);
    const std::string text =
        std::to_string(static_cast<int>(ring.error().code)) + " " + ring.error().message;
    (void)!::write(pipe_fds[1], text.data(), text.size());
    ::_exit(0);
  }
  ::close(pipe_fds[1]);
  char buffer[1024] = {};
  const ssize_t got = ::read(pipe_fds[0], buffer, sizeof(buffer) - 1);
  ::close(pipe_fds[0]);
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << WEXITSTATUS(status);
  ASSERT_GT(got, 0);
  const std::string text(buffer, static_cast<std::size_t>(got));
  EXPECT_EQ(text.substr(0, text.find(' ')),
            std::to_string(static_cast<int>(RingErrc::kForeignOwner)));
  EXPECT_NE(text.find("/dev/shm" + name.str()), std::string::npos) << text;
  EXPECT_NE(text.find("uid 0"), std::string::npos) << text;
  EXPECT_NE(text.find("cannot be removed"), std::string::npos) << text;
}

// Our own segment that group or others may write cannot be trusted: it is replaced.
TEST(RingSegmentAccessTest, OwnSegmentWritableByOthersIsReplaced) {
  ShmName name;
  leave_forged_segment(name, [](detail::SegmentHeader&) {});
  chmod_segment(name, 0666);
  auto ring = ShmRing::create(name.str(), 64, 16);
  ASSERT_TRUE(ring) << ring.error().message;
  EXPECT_TRUE(ring->replaced_stale());
  EXPECT_NE(ring->stale_reason().find("0666"), std::string::npos) << ring->stale_reason();
  EXPECT_EQ(stat_of(name).st_mode & 07777, 0640U);
}

// A header claiming that pid 1 (alive, its start time copied from /proc) owns the segment does
// not block a start: its newest sign of life is old, or in the future. Without the heartbeat
// bound, the same claim is believed (what the bound is for).
TEST(RingSegmentAccessTest, ForgedLivePidOneClaimDoesNotBlockAStart) {
  const std::uint64_t pid1_start = start_time_of_pid1();
  const MonoTimeNs now = test::now_ns();
  {
    ShmName name("old");
    leave_forged_segment(name, [&](detail::SegmentHeader& h) {
      h.owner_pid = 1;
      h.owner_start_time = pid1_start;
      h.created_ns = now - 60'000'000'000;
      h.producer_heartbeat_ns.store(now - 30'000'000'000);
      h.last_pushed_ns.store(0);
    });
    if (::geteuid() == 0) {
      CreateOptions believe_pids;
      believe_pids.stale_after_ns = 0;
      auto believed = ShmRing::create(name.str(), 64, 16, believe_pids);
      ASSERT_FALSE(believed) << "pid 1 runs as root like us: only the heartbeat can tell";
      EXPECT_EQ(believed.error().code, RingErrc::kOwnerAlive);
    }
    auto ring = ShmRing::create(name.str(), 64, 16);
    ASSERT_TRUE(ring) << ring.error().message;
    EXPECT_TRUE(ring->replaced_stale());
    if (::geteuid() == 0) {
      EXPECT_NE(
          ring->stale_reason().find("newest sign of life (heartbeat, commit or creation) is 30"),
          std::string::npos)
          << ring->stale_reason();
    } else {
      EXPECT_NE(ring->stale_reason().find("runs as uid 0"), std::string::npos)
          << ring->stale_reason();
    }
  }
  {
    ShmName name("future");
    leave_forged_segment(name, [&](detail::SegmentHeader& h) {
      h.owner_pid = 1;
      h.owner_start_time = pid1_start;
      h.producer_heartbeat_ns.store(now + 3'600'000'000'000);
    });
    auto ring = ShmRing::create(name.str(), 64, 16);
    ASSERT_TRUE(ring) << ring.error().message;
    EXPECT_TRUE(ring->replaced_stale());
    if (::geteuid() == 0) {
      EXPECT_NE(ring->stale_reason().find("future"), std::string::npos) << ring->stale_reason();
    }
  }
}

// An unprivileged user's segment whose header names pid 1 (root's process) as owner: the claim
// does not fit the file's owner and is void, even with a fresh heartbeat.
TEST(RingSegmentAccessTest, ClaimedOwnerOfAnotherUserIsVoid) {
  if (::geteuid() != 0) GTEST_SKIP() << "needs root to switch to an unprivileged user";
  ShmName name;
  const pid_t child = ::fork();
  if (child == 0) {
    if (::setgid(kNobody) != 0 || ::setuid(kNobody) != 0) ::_exit(3);
    leave_forged_segment(name, [&](detail::SegmentHeader& h) {
      h.owner_pid = 1;
      h.owner_start_time = start_time_of_pid1();
      h.producer_heartbeat_ns.store(test::now_ns());
    });
    auto ring = ShmRing::create(name.str(), 64, 16);
    if (!ring) ::_exit(4);
    ::_exit(ring->stale_reason().find("runs as uid 0") != std::string::npos ? 0 : 5);
  }
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << WEXITSTATUS(status);
}

}  // namespace
}  // namespace safetrack::ipc
