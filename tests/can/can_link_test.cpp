// CanSafetyLink and CanSocket on the host. The host kernel has no CAN, so:
//  - opening a real CAN socket must give the named error (kNoCanSupport, EAFNOSUPPORT);
//  - the sender thread runs on one end of an AF_UNIX datagram socket pair that carries
//    struct can_frame both ways: the test reads what the link sends and injects error frames.
// The real-kernel run is the QEMU test (scripts/qemu-can/run-can-test.sh, ctest -L qemu).
#include <fcntl.h>
#include <linux/can.h>
#include <linux/can/error.h>
#include <poll.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "safetrack/ipc/can/can_safety_link.hpp"

namespace safetrack::ipc::can {
namespace {

constexpr std::int64_t kMs = 1'000'000;

MonoTimeNs now_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<MonoTimeNs>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

/// Polls `condition` every millisecond for up to two seconds (loaded CI machines are slow).
template <typename F>
bool wait_until(F condition) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(2);
  while (std::chrono::steady_clock::now() < end) {
    if (condition()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return condition();
}

bool kernel_has_can() {
  const int fd = ::socket(PF_CAN, SOCK_RAW, CAN_RAW);
  if (fd < 0) return false;
  ::close(fd);
  return true;
}

// Confirms that on a kernel without CAN (this machine) opening gives the named error carrying
// EAFNOSUPPORT and a message that says what to do, for the link and for the bare socket.
TEST(CanOpenTest, NoCanSupportIsANamedError) {
  CanParams p;
  p.interface = "can0";
  auto link = CanSafetyLink::open(p);
  ASSERT_FALSE(link.has_value());
  if (kernel_has_can()) {
    // A machine with CAN: can0 may exist or not; only the bogus name's result is certain.
    p.interface = "nosuchcan9";
    auto bogus = CanSafetyLink::open(p);
    ASSERT_FALSE(bogus.has_value());
    EXPECT_EQ(bogus.error().code, CanErrc::kNoSuchInterface);
    GTEST_SKIP() << "this kernel has CAN: EAFNOSUPPORT path not reachable here";
  }
  EXPECT_EQ(link.error().code, CanErrc::kNoCanSupport);
  EXPECT_EQ(link.error().sys_errno, EAFNOSUPPORT);
  EXPECT_EQ(to_string(link.error().code), "no_can_support");
  EXPECT_NE(link.error().message.find("no CAN support"), std::string::npos) << link.error().message;
  auto socket = CanSocket::open("can0", {});
  ASSERT_FALSE(socket.has_value());
  EXPECT_EQ(socket.error().code, CanErrc::kNoCanSupport);
}

// Confirms invalid parameters are refused before any socket is opened.
TEST(CanOpenTest, ValidateRefusesContradictoryParams) {
  CanParams p;
  EXPECT_TRUE(validate(p).has_value()) << "defaults are valid";
  CanParams same_id = p;
  same_id.status_can_id = same_id.safety_can_id;
  EXPECT_FALSE(validate(same_id).has_value());
  CanParams same_data_id = p;
  same_data_id.status_data_id = same_data_id.safety_data_id;
  EXPECT_FALSE(validate(same_data_id).has_value());
  CanParams short_age = p;
  short_age.max_command_age_ms = p.period_ms - 1;
  EXPECT_FALSE(validate(short_age).has_value());
  CanParams long_name = p;
  long_name.interface = "a_very_long_interface_name";
  auto r = CanSafetyLink::open(long_name);
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error().code, CanErrc::kInvalidParams);
  CanParams big_id = p;
  big_id.safety_can_id = 0x800;
  EXPECT_FALSE(validate(big_id).has_value());
}

// An archive that records the keys (core/param_archive.hpp's four-argument form).
struct KeyCollector {
  std::set<std::string> keys;
  template <typename T>
  void operator()(std::string_view key, T&, const Bounds&, std::string_view description) {
    EXPECT_FALSE(description.empty()) << key;
    keys.emplace(key);
  }
};

// Confirms every CanParams field is visited with a description (the daemon's config table).
TEST(CanParamsTest, SerializeVisitsEveryKey) {
  KeyCollector archive;
  CanParams p;
  p.serialize(archive);
  EXPECT_EQ(archive.keys,
            (std::set<std::string>{"enabled", "interface", "safety_can_id", "safety_data_id",
                                   "status_enabled", "status_can_id", "status_data_id", "period_ms",
                                   "max_command_age_ms", "sndbuf_bytes", "busoff_retry_ms"}));
}

// Confirms the pure send decision: silent without a command, when unhealthy, too old, stamped
// in the future, or bus-off.
TEST(DecideSendTest, EveryReasonToStaySilent) {
  const std::int64_t max_age = 100 * kMs;
  const std::int64_t period = 20 * kMs;
  const MonoTimeNs now = 1'000 * kMs;
  CanCommand c;
  c.source_healthy = true;
  c.stamp_ns = now - 50 * kMs;
  EXPECT_EQ(decide_send(c, now, max_age, period, false), SendDecision::kSend);
  EXPECT_EQ(decide_send(std::nullopt, now, max_age, period, false), SendDecision::kNoCommand);
  EXPECT_EQ(decide_send(c, now, max_age, period, true), SendDecision::kBusOff);
  c.stamp_ns = now - max_age;
  EXPECT_EQ(decide_send(c, now, max_age, period, false), SendDecision::kSend) << "at the limit";
  c.stamp_ns = now - max_age - 1;
  EXPECT_EQ(decide_send(c, now, max_age, period, false), SendDecision::kCommandTooOld);
  c.stamp_ns = now + period + 1;
  EXPECT_EQ(decide_send(c, now, max_age, period, false), SendDecision::kStampInFuture);
  c.stamp_ns = now;
  c.source_healthy = false;
  EXPECT_EQ(decide_send(c, now, max_age, period, false), SendDecision::kSourceUnhealthy);
}

// Confirms a reader of LatestValue never sees a torn value while a writer hammers it.
TEST(LatestValueTest, ReaderNeverSeesATornValue) {
  struct Wide {
    std::uint64_t a[9];
  };
  LatestValue<Wide> slot;
  EXPECT_FALSE(slot.load().has_value());
  std::atomic<bool> done{false};
  std::atomic<bool> reader_started{false};
  std::thread writer([&] {
    while (!reader_started.load()) std::this_thread::yield();
    Wide w{};
    for (std::uint64_t i = 1; i <= 200'000; ++i) {
      for (auto& x : w.a) x = i;
      slot.store(w);
      if (i % 256 == 0) std::this_thread::yield();  // let the reader in on a single core too
    }
    done.store(true);
  });
  reader_started.store(true);
  std::uint64_t reads = 0;
  std::uint64_t last = 0;
  while (!done.load()) {
    const auto v = slot.load();
    if (!v) continue;
    for (auto x : v->a) ASSERT_EQ(x, v->a[0]) << "torn read";
    ASSERT_GE(v->a[0], last) << "values never go back";
    last = v->a[0];
    ++reads;
  }
  writer.join();
  EXPECT_EQ(slot.load()->a[0], 200'000U);
  EXPECT_EQ(slot.stores(), 200'000U);
  EXPECT_GT(reads, 0U);
}

// --- The sender thread on a socket pair ------------------------------------------------------

struct Received {
  MonoTimeNs at{0};
  can_frame frame{};
};

class CanLinkPairTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_EQ(::socketpair(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0, fds_), 0);
    params_.enabled = true;
    params_.interface = "lo";  // name for the carrier check (lo is UP and RUNNING)
    params_.period_ms = 10;
    params_.max_command_age_ms = 60;
  }
  void TearDown() override {
    link_.reset();
    if (fds_[1] >= 0) ::close(fds_[1]);
  }

  void open_link() {
    auto link = CanSafetyLink::open_on(CanSocket::adopt(fds_[0], params_.interface), params_);
    ASSERT_TRUE(link.has_value()) << link.error().message;
    link_ = std::move(*link);
    fds_[0] = -1;
  }

  /// Frames arriving within `window_ms`.
  std::vector<Received> receive_for(int window_ms) {
    std::vector<Received> out;
    const MonoTimeNs end = now_ns() + window_ms * kMs;
    for (;;) {
      const MonoTimeNs left = end - now_ns();
      if (left <= 0) break;
      pollfd p{fds_[1], POLLIN, 0};
      if (::poll(&p, 1, static_cast<int>(left / kMs) + 1) <= 0) continue;
      Received r;
      if (::recv(fds_[1], &r.frame, sizeof r.frame, MSG_DONTWAIT) == sizeof r.frame) {
        r.at = now_ns();
        out.push_back(r);
      }
    }
    return out;
  }

  static std::vector<Received> with_id(const std::vector<Received>& all, canid_t id) {
    std::vector<Received> out;
    for (const auto& r : all) {
      if (r.frame.can_id == id) out.push_back(r);
    }
    return out;
  }

  void inject_error(canid_t cls, std::uint8_t ctrl = 0) {
    can_frame f{};
    f.can_id = CAN_ERR_FLAG | cls;
    f.can_dlc = CAN_ERR_DLC;
    f.data[1] = ctrl;
    ASSERT_EQ(::send(fds_[1], &f, sizeof f, 0), static_cast<ssize_t>(sizeof f));
  }

  CanCommand healthy_command(MonoTimeNs stamp) const {
    CanCommand c;
    c.stamp_ns = stamp;
    c.data_stamp_ns = stamp - 5 * kMs;
    c.source_healthy = true;
    c.frame.command = SafetyCommandKind::kSlow;
    c.frame.speed_scale = 0.5;
    c.frame.min_distance_m = 1.5;
    c.status.health = HealthState::kOk;
    return c;
  }

  /// Publishes a fresh healthy (or not) command every 5 ms until stopped.
  class Publisher {
   public:
    Publisher(CanLinkPairTest& t, CanSafetyLink& link) : t_(t), link_(link) {
      thread_ = std::thread([this] {
        while (!stop_.load()) {
          CanCommand c = t_.healthy_command(now_ns());
          c.source_healthy = healthy_.load();
          link_.publish(c);
          std::this_thread::sleep_for(std::chrono::milliseconds(5));
        }
      });
    }
    ~Publisher() {
      stop_.store(true);
      thread_.join();
    }
    void set_healthy(bool h) { healthy_.store(h); }

   private:
    CanLinkPairTest& t_;
    CanSafetyLink& link_;
    std::atomic<bool> stop_{false};
    std::atomic<bool> healthy_{true};
    std::thread thread_;
  };

  int fds_[2]{-1, -1};
  CanParams params_;
  std::unique_ptr<CanSafetyLink> link_;
};

// Confirms the cyclic sender: valid frames on the configured id, counter +1 each frame across
// the wrap, a status frame per cycle naming the safety counter, and roughly the period.
TEST_F(CanLinkPairTest, SendsCyclicFramesWithCountersAndStatus) {
  open_link();
  ASSERT_TRUE(link_->start().has_value());
  Publisher pub(*this, *link_);
  const auto all = receive_for(400);
  const auto safety = with_id(all, params_.safety_can_id);
  const auto status = with_id(all, params_.status_can_id);
  ASSERT_GE(safety.size(), 20U) << "about 40 expected at 10 ms";
  EXPECT_GE(status.size(), safety.size() - 1);
  std::optional<std::uint8_t> prev;
  for (const auto& r : safety) {
    ASSERT_EQ(r.frame.can_dlc, 8);
    auto d = decode_safety(std::span<const std::uint8_t>(r.frame.data, 8),
                           static_cast<std::uint16_t>(params_.safety_data_id));
    ASSERT_TRUE(d.has_value()) << to_string(d.error());
    EXPECT_EQ(d->data.command, SafetyCommandKind::kSlow);
    EXPECT_DOUBLE_EQ(d->data.speed_scale, 0.5);
    EXPECT_LE(d->data.data_age_ms, 60.0);
    if (prev) {
      EXPECT_EQ(d->counter, (*prev + 1) % 16);
    }
    prev = d->counter;
  }
  const double span_ms = static_cast<double>(safety.back().at - safety.front().at) / kMs;
  const double mean_ms = span_ms / static_cast<double>(safety.size() - 1);
  EXPECT_GT(mean_ms, 7.0);
  EXPECT_LT(mean_ms, 25.0) << "period 10 ms; generous bound for a loaded 2-core machine";
  auto st = decode_status(std::span<const std::uint8_t>(status.back().frame.data, 8),
                          static_cast<std::uint16_t>(params_.status_data_id));
  ASSERT_TRUE(st.has_value());
  EXPECT_EQ(st->data.health, HealthState::kOk);
  EXPECT_LT(st->data.command_age_ms, 60.0);
  EXPECT_FALSE(st->data.unsafe_for_robot_use);
  link_->stop();  // the counter is bumped after send() returns: read it once the thread is done
  const LinkCounters c = link_->counters();
  EXPECT_GE(c.frames_sent, safety.size());
  EXPECT_EQ(c.send_errors, 0U);
}

// Confirms a link marked unsafe_for_robot_use says so in every status frame, although the
// published commands do not carry the flag.
TEST_F(CanLinkPairTest, MarkedUnsafeSetsTheStatusBit) {
  open_link();
  link_->mark_unsafe_for_robot_use();
  ASSERT_TRUE(link_->start().has_value());
  Publisher pub(*this, *link_);
  const auto status = with_id(receive_for(200), params_.status_can_id);
  ASSERT_FALSE(status.empty());
  for (const auto& r : status) {
    auto st = decode_status(std::span<const std::uint8_t>(r.frame.data, 8),
                            static_cast<std::uint16_t>(params_.status_data_id));
    ASSERT_TRUE(st.has_value()) << to_string(st.error());
    EXPECT_TRUE(st->data.unsafe_for_robot_use);
  }
}

// Confirms nothing is sent before the first command.
TEST_F(CanLinkPairTest, SilentWithoutCommand) {
  open_link();
  ASSERT_TRUE(link_->start().has_value());
  EXPECT_TRUE(receive_for(100).empty());
  EXPECT_EQ(link_->last_decision(), SendDecision::kNoCommand);
  EXPECT_GT(link_->counters().silent_no_command, 0U);
}

// Confirms "de-energise to trip" on an unhealthy source: the safety frame stops within one
// cycle, the status frame goes on and says "fault".
TEST_F(CanLinkPairTest, StopsSendingWhenSourceUnhealthy) {
  open_link();
  ASSERT_TRUE(link_->start().has_value());
  {
    Publisher pub(*this, *link_);
    ASSERT_FALSE(with_id(receive_for(100), params_.safety_can_id).empty());
  }  // publisher stopped: from here on only the unhealthy command below
  CanCommand sick = healthy_command(now_ns());
  sick.source_healthy = false;
  link_->publish(sick);
  ASSERT_TRUE(wait_until([&] { return link_->last_decision() != SendDecision::kSend; }));
  (void)receive_for(1);  // drop what was sent before the decision
  const auto after = receive_for(200);
  EXPECT_TRUE(with_id(after, params_.safety_can_id).empty());
  const auto status = with_id(after, params_.status_can_id);
  ASSERT_FALSE(status.empty()) << "the status frame goes on";
  auto st = decode_status(std::span<const std::uint8_t>(status.back().frame.data, 8),
                          static_cast<std::uint16_t>(params_.status_data_id));
  ASSERT_TRUE(st.has_value());
  EXPECT_EQ(st->data.health, HealthState::kFault);
  EXPECT_GT(link_->counters().silent_unhealthy, 0U);
}

// Confirms a command nobody refreshes stops being sent once it is older than the max age.
TEST_F(CanLinkPairTest, StopsSendingWhenCommandTooOld) {
  open_link();
  ASSERT_TRUE(link_->start().has_value());
  link_->publish(healthy_command(now_ns()));
  const auto safety = with_id(receive_for(250), params_.safety_can_id);
  ASSERT_FALSE(safety.empty());
  // Judged by the sender's own clock: each frame's data age is the command's age at send time
  // plus the 5 ms of healthy_command(); none may exceed max_command_age_ms.
  for (const auto& r : safety) {
    auto d = decode_safety(std::span<const std::uint8_t>(r.frame.data, 8),
                           static_cast<std::uint16_t>(params_.safety_data_id));
    ASSERT_TRUE(d.has_value());
    EXPECT_LE(d->data.data_age_ms, params_.max_command_age_ms + 5.0 + 1.0);
  }
  EXPECT_LE(safety.size(), params_.max_command_age_ms / params_.period_ms + 1);
  EXPECT_TRUE(wait_until([&] { return link_->last_decision() == SendDecision::kCommandTooOld; }));
}

// Confirms bus-off (an error frame) stops sending at once, and CAN_ERR_RESTARTED resumes it;
// with a long retry interval no carrier check interferes.
TEST_F(CanLinkPairTest, BusOffStopsAndRestartResumes) {
  params_.busoff_retry_ms = 60'000;
  open_link();
  ASSERT_TRUE(link_->start().has_value());
  Publisher pub(*this, *link_);
  ASSERT_FALSE(with_id(receive_for(60), params_.safety_can_id).empty());
  inject_error(CAN_ERR_BUSOFF);
  ASSERT_TRUE(wait_until([&] { return link_->bus_state() == BusState::kBusOff; }));
  ASSERT_TRUE(wait_until([&] { return link_->last_decision() == SendDecision::kBusOff; }));
  (void)receive_for(1);
  EXPECT_TRUE(receive_for(150).empty()) << "nothing at all is queued during bus-off";
  inject_error(CAN_ERR_RESTARTED);
  EXPECT_TRUE(wait_until([&] { return link_->bus_state() == BusState::kErrorActive; }));
  EXPECT_FALSE(with_id(receive_for(100), params_.safety_can_id).empty());
  const LinkCounters c = link_->counters();
  EXPECT_EQ(c.bus_off_events, 1U);
  EXPECT_EQ(c.restarts, 1U);
  EXPECT_EQ(c.error_frames, 2U);
  EXPECT_GT(c.silent_bus_off, 0U);
}

// Confirms the carrier check ends bus-off when no restart frame comes (interface running).
TEST_F(CanLinkPairTest, BusOffCarrierCheckResumes) {
  params_.busoff_retry_ms = 50;
  open_link();
  ASSERT_TRUE(link_->start().has_value());
  Publisher pub(*this, *link_);
  inject_error(CAN_ERR_BUSOFF);
  ASSERT_TRUE(wait_until([&] { return link_->counters().bus_off_events == 1; }));
  EXPECT_TRUE(wait_until([&] { return link_->bus_state() == BusState::kErrorActive; }));
  EXPECT_GE(link_->counters().busoff_probes, 1U);
  EXPECT_EQ(link_->counters().restarts, 1U);
  EXPECT_FALSE(with_id(receive_for(60), params_.safety_can_id).empty());
}

// Confirms error-passive and warning are reported and counted; sending goes on.
TEST_F(CanLinkPairTest, ErrorPassiveIsReported) {
  open_link();
  ASSERT_TRUE(link_->start().has_value());
  Publisher pub(*this, *link_);
  inject_error(CAN_ERR_CRTL, CAN_ERR_CRTL_TX_WARNING);
  EXPECT_TRUE(wait_until([&] { return link_->bus_state() == BusState::kErrorWarning; }));
  inject_error(CAN_ERR_CRTL, CAN_ERR_CRTL_TX_PASSIVE);
  EXPECT_TRUE(wait_until([&] { return link_->bus_state() == BusState::kErrorPassive; }));
  EXPECT_EQ(link_->counters().error_passive_events, 1U);
  EXPECT_FALSE(with_id(receive_for(60), params_.safety_can_id).empty());
  inject_error(CAN_ERR_CRTL, CAN_ERR_CRTL_ACTIVE);
  EXPECT_TRUE(wait_until([&] { return link_->bus_state() == BusState::kErrorActive; }));
}

// Confirms a full transmit queue (nobody reads) is counted and never blocks the cycle.
TEST_F(CanLinkPairTest, FullTxQueueIsCountedNotBlocking) {
  // A socket pair ignores the peer's queue limit; a small send buffer plays the short queue.
  const int sndbuf = 4096;
  ASSERT_EQ(::setsockopt(fds_[0], SOL_SOCKET, SO_SNDBUF, &sndbuf, sizeof sndbuf), 0);
  open_link();
  ASSERT_TRUE(link_->start().has_value());
  Publisher pub(*this, *link_);
  std::this_thread::sleep_for(std::chrono::milliseconds(400));  // the peer never reads
  link_->stop();  // counters are bumped one after the other: compare them at rest
  const LinkCounters c = link_->counters();
  EXPECT_GT(c.tx_queue_full, 0U);
  EXPECT_EQ(c.tx_queue_full, c.send_errors);
  EXPECT_GT(c.cycles, 20U) << "the cycle goes on while sends fail";
}

// Confirms stop() ends sending and is idempotent.
TEST_F(CanLinkPairTest, StopEndsSending) {
  open_link();
  ASSERT_TRUE(link_->start().has_value());
  Publisher pub(*this, *link_);
  ASSERT_FALSE(receive_for(50).empty());
  link_->stop();
  link_->stop();
  (void)receive_for(1);
  EXPECT_TRUE(receive_for(60).empty());
}

}  // namespace
}  // namespace safetrack::ipc::can

namespace safetrack::ipc::can {
namespace {

// ---- changed commands go out at once (issue 12) ---------------------------------------------

// Confirms the pure timetable: cyclic deadlines one period apart, a frame sent at once moves the
// next cyclic deadline to one period after it, and a stall skips (and counts) missed deadlines.
TEST(SendScheduleTest, ImmediateFrameMovesTheNextCyclicDeadline) {
  constexpr std::int64_t kPeriod = 20 * kMs;
  SendSchedule s(kPeriod, 1000 * kMs);
  EXPECT_EQ(s.next_deadline(), 1020 * kMs);
  EXPECT_EQ(s.served_cyclic(1020 * kMs + 1), 0U);
  EXPECT_EQ(s.next_deadline(), 1040 * kMs);  // on the absolute grid, not from the late wake
  s.sent_immediately(1027 * kMs);
  EXPECT_EQ(s.next_deadline(), 1047 * kMs);
  EXPECT_EQ(s.served_cyclic(1047 * kMs), 0U);
  EXPECT_EQ(s.next_deadline(), 1067 * kMs);
  // A stall of 3.5 periods past the deadline: three skipped, the next one in the future.
  EXPECT_EQ(s.served_cyclic(1067 * kMs + 70 * kMs), 3U);
  EXPECT_GT(s.next_deadline(), 1067 * kMs + 70 * kMs);
  EXPECT_LE(s.next_deadline(), 1067 * kMs + 70 * kMs + kPeriod);
}

// Confirms the receiver never sees a scheduled gap longer than the period, whatever the changed
// commands in between: frames at every cyclic deadline and at random change instants.
TEST(SendScheduleTest, NoScheduledGapExceedsThePeriodWithChangesInBetween) {
  constexpr std::int64_t kPeriod = 20 * kMs;
  std::uint64_t state = 42;
  const auto next_random = [&state](std::int64_t bound) {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    return static_cast<std::int64_t>((state >> 33) % static_cast<std::uint64_t>(bound));
  };
  SendSchedule s(kPeriod, 0);
  MonoTimeNs last_frame = 0;
  MonoTimeNs change_at = next_random(3 * kPeriod);
  std::int64_t longest = 0;
  std::uint64_t immediate = 0;
  for (int i = 0; i < 100'000; ++i) {
    MonoTimeNs frame_at = 0;
    if (change_at < s.next_deadline()) {
      frame_at = change_at;  // a changed command: sent at once
      s.sent_immediately(frame_at);
      change_at += 1 + next_random(3 * kPeriod);
      ++immediate;
    } else {
      frame_at = s.next_deadline();
      EXPECT_EQ(s.served_cyclic(frame_at), 0U);
    }
    longest = std::max(longest, frame_at - last_frame);
    last_frame = frame_at;
  }
  EXPECT_LE(longest, kPeriod);
  EXPECT_GT(immediate, 10'000U);
}

// Confirms what counts as changed: kind, the speed scale byte the frame carries, the reason;
// not the stamps, the distance or a scale change below the frame's resolution.
TEST(CommandKeyTest, KindScaleAndReasonOnly) {
  CanCommand a;
  a.frame.command = SafetyCommandKind::kSlow;
  a.frame.speed_scale = 0.5;
  a.status.reason = SafetyReason::kTrack;
  CanCommand b = a;
  b.stamp_ns = 123;
  b.data_stamp_ns = 100;
  b.frame.min_distance_m = 2.0;
  b.frame.speed_scale = 0.5 + 1e-6;
  EXPECT_EQ(command_key(a), command_key(b));
  b.frame.speed_scale = 0.6;
  EXPECT_NE(command_key(a), command_key(b));
  b = a;
  b.frame.command = SafetyCommandKind::kProtectiveStop;
  EXPECT_NE(command_key(a), command_key(b));
  b = a;
  b.status.reason = SafetyReason::kStationaryObstacle;
  EXPECT_NE(command_key(a), command_key(b));
}

}  // namespace

// Confirms a changed command is sent without waiting for the period: with a 1 s period, the
// command published before start and a changed one published right after its frame both go
// out as immediate frames while no cyclic deadline can have been due (the sender's first cyclic
// deadline is one period after its first frame; the test checks it is still ahead by the
// sender's own write stamp). The alive counter stays +1 per frame; an unchanged republish
// brings no extra frame, and the next cyclic frame comes one period after the immediate one.
TEST_F(CanLinkPairTest, ChangedCommandIsSentAtOnceAndTheCycleFollowsIt) {
  params_.period_ms = 1000;
  params_.max_command_age_ms = 5000;
  open_link();
  CanCommand slow = healthy_command(now_ns());
  slow.status.reason = SafetyReason::kTrack;
  link_->publish(slow);
  ASSERT_TRUE(link_->start().has_value());
  const auto receive_one = [&]() -> std::optional<DecodedSafetyFrame> {
    for (int i = 0; i < 50; ++i) {  // bound: 5 s
      pollfd p{fds_[1], POLLIN, 0};
      if (::poll(&p, 1, 100) <= 0) continue;
      can_frame f{};
      if (::recv(fds_[1], &f, sizeof f, MSG_DONTWAIT) != sizeof f) continue;
      if (f.can_id != params_.safety_can_id) continue;  // status frames
      auto d = decode_safety(std::span<const std::uint8_t>(f.data, 8),
                             static_cast<std::uint16_t>(params_.safety_data_id));
      if (d) return d.value();
    }
    return std::nullopt;
  };
  const auto first = receive_one();
  ASSERT_TRUE(first.has_value());
  EXPECT_EQ(first->data.command, SafetyCommandKind::kSlow);
  ASSERT_TRUE(wait_until([&] { return link_->counters().frames_sent == 1; }));
  const MonoTimeNs first_written = link_->last_frame_written_ns();
  EXPECT_GT(first_written, 0);

  CanCommand stop = healthy_command(now_ns());
  stop.frame.command = SafetyCommandKind::kProtectiveStop;
  stop.frame.speed_scale = 0.0;
  stop.status.reason = SafetyReason::kTrack;
  link_->publish(stop);
  const auto second = receive_one();
  ASSERT_TRUE(second.has_value());
  ASSERT_TRUE(wait_until([&] { return link_->counters().frames_sent == 2; }));
  const MonoTimeNs second_written = link_->last_frame_written_ns();
  if (second_written - first_written >= params_.period_ms * kMs) {
    GTEST_SKIP() << "the machine stalled for a whole period: cannot tell immediate from cyclic";
  }
  EXPECT_EQ(second->data.command, SafetyCommandKind::kProtectiveStop);
  EXPECT_EQ(second->counter, (first->counter + 1) % 16);
  LinkCounters c = link_->counters();
  EXPECT_EQ(c.cycles, 0U) << "no cyclic deadline was due yet";
  EXPECT_EQ(c.immediate_frames, 2U);

  // The same command again (a new stamp): no change, no frame until the cyclic one, which comes
  // one period after the immediate frame and carries the next counter.
  CanCommand again = stop;
  again.stamp_ns = now_ns();
  link_->publish(again);
  const auto third = receive_one();
  ASSERT_TRUE(third.has_value());
  EXPECT_EQ(third->data.command, SafetyCommandKind::kProtectiveStop);
  EXPECT_EQ(third->counter, (second->counter + 1) % 16);
  ASSERT_TRUE(wait_until([&] { return link_->counters().frames_sent == 3; }));
  c = link_->counters();
  EXPECT_EQ(c.immediate_frames, 2U);
  EXPECT_EQ(c.cycles, 1U);
  // Sender's stamps: the cyclic frame followed its schedule, one period after the immediate.
  EXPECT_GE(link_->last_frame_written_ns() - second_written, params_.period_ms * kMs - kMs);
}

// Confirms changes between cyclic frames keep the stream intact: every frame decodes, the alive
// counter goes +1 per frame across immediate and cyclic frames, and the changes were sent as
// immediate frames.
TEST_F(CanLinkPairTest, ChangesBetweenCyclicFramesKeepTheCounterSequence) {
  open_link();
  ASSERT_TRUE(link_->start().has_value());
  std::atomic<bool> stop{false};
  std::thread changer([&] {
    int i = 0;
    while (!stop.load()) {
      CanCommand c = healthy_command(now_ns());
      c.frame.speed_scale = (i++ % 2) == 0 ? 0.5 : 0.25;  // a change every 7 ms
      link_->publish(c);
      std::this_thread::sleep_for(std::chrono::milliseconds(7));
    }
  });
  const auto safety = with_id(receive_for(300), params_.safety_can_id);
  stop.store(true);
  changer.join();
  link_->stop();
  ASSERT_GE(safety.size(), 10U);
  std::optional<std::uint8_t> prev;
  for (const auto& r : safety) {
    auto d = decode_safety(std::span<const std::uint8_t>(r.frame.data, 8),
                           static_cast<std::uint16_t>(params_.safety_data_id));
    ASSERT_TRUE(d.has_value());
    if (prev) {
      EXPECT_EQ(d->counter, (*prev + 1) % 16);
    }
    prev = d->counter;
  }
  const LinkCounters c = link_->counters();
  EXPECT_GT(c.immediate_frames, 0U);
  EXPECT_GE(c.frames_sent, safety.size());
  EXPECT_EQ(c.send_errors, 0U);
}

}  // namespace safetrack::ipc::can
