#include "safetrack/ipc/can/can_safety_link.hpp"

#include <linux/futex.h>
#include <net/if.h>
#include <sys/ioctl.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <ctime>
#include <system_error>

namespace safetrack::ipc::can {
namespace {

constexpr std::int64_t kNsPerMs = 1'000'000;

MonoTimeNs mono_now() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<MonoTimeNs>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

timespec to_timespec(MonoTimeNs ns) noexcept {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(ns / 1'000'000'000);
  ts.tv_nsec = static_cast<long>(ns % 1'000'000'000);
  return ts;
}

void bump(std::atomic<std::uint64_t>& c) noexcept {
  // Single writer (the sender thread): a plain load + store is enough and cheaper than an RMW.
  c.store(c.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
}

Unexpected<CanError> invalid(std::string message) {
  return Unexpected{CanError{CanErrc::kInvalidParams, 0, std::move(message)}};
}

}  // namespace

struct CanSafetyLink::AtomicCounters {
  std::atomic<std::uint64_t> cycles{0};
  std::atomic<std::uint64_t> overruns{0};
  std::atomic<std::uint64_t> frames_sent{0};
  std::atomic<std::uint64_t> status_sent{0};
  std::atomic<std::uint64_t> send_errors{0};
  std::atomic<std::uint64_t> tx_queue_full{0};
  std::atomic<std::uint64_t> link_down{0};
  std::atomic<std::uint64_t> error_frames{0};
  std::atomic<std::uint64_t> bus_off_events{0};
  std::atomic<std::uint64_t> error_passive_events{0};
  std::atomic<std::uint64_t> restarts{0};
  std::atomic<std::uint64_t> busoff_probes{0};
  std::atomic<std::uint64_t> silent_no_command{0};
  std::atomic<std::uint64_t> silent_unhealthy{0};
  std::atomic<std::uint64_t> silent_too_old{0};
  std::atomic<std::uint64_t> silent_future_stamp{0};
  std::atomic<std::uint64_t> silent_bus_off{0};
  std::atomic<std::uint64_t> immediate_frames{0};
};

std::uint32_t command_key(const CanCommand& c) noexcept {
  const auto kind = static_cast<std::uint32_t>(c.frame.command);
  const bool stop = c.frame.command == SafetyCommandKind::kProtectiveStop;
  const std::uint32_t scale = stop ? 0U : encode_speed_scale(c.frame.speed_scale);
  const auto reason = static_cast<std::uint32_t>(c.status.reason);
  return (kind & 0xFFU) | (scale << 8) | ((reason & 0xFFU) << 16);
}

void CanSafetyLink::publish(const CanCommand& command) noexcept {
  slot_.store(command);
  const std::uint32_t key = command_key(command);
  if (published_key_.exchange(key, std::memory_order_acq_rel) != key) wake_sender();
}

void CanSafetyLink::wake_sender() noexcept {
  // Release: the slot store above is visible to the sender that sees the new sequence.
  change_seq_.fetch_add(1, std::memory_order_release);
  (void)::syscall(SYS_futex, &change_seq_, FUTEX_WAKE_PRIVATE, 1, nullptr, nullptr, 0);
}

std::string_view to_string(SendDecision decision) noexcept {
  switch (decision) {
    case SendDecision::kSend:
      return "send";
    case SendDecision::kNoCommand:
      return "no_command";
    case SendDecision::kSourceUnhealthy:
      return "source_unhealthy";
    case SendDecision::kCommandTooOld:
      return "command_too_old";
    case SendDecision::kStampInFuture:
      return "stamp_in_future";
    case SendDecision::kBusOff:
      return "bus_off";
  }
  return "unknown";
}

SendDecision decide_send(const std::optional<CanCommand>& latest, MonoTimeNs now_ns,
                         std::int64_t max_age_ns, std::int64_t period_ns, bool bus_off) noexcept {
  if (bus_off) return SendDecision::kBusOff;
  if (!latest) return SendDecision::kNoCommand;
  if (!latest->source_healthy) return SendDecision::kSourceUnhealthy;
  const std::int64_t age = now_ns - latest->stamp_ns;
  if (age < -period_ns) return SendDecision::kStampInFuture;
  if (age > max_age_ns) return SendDecision::kCommandTooOld;
  return SendDecision::kSend;
}

CanStatus validate(const CanParams& p) {
  if (p.safety_can_id > 0x7FF || p.status_can_id > 0x7FF) {
    return invalid("CAN ids must be 11-bit (0..0x7FF)");
  }
  if (p.safety_data_id > 0xFFFF || p.status_data_id > 0xFFFF) {
    return invalid("data ids must be 16-bit (0..0xFFFF)");
  }
  if (p.status_enabled && p.status_can_id == p.safety_can_id) {
    return invalid("status_can_id must differ from safety_can_id");
  }
  if (p.status_enabled && p.status_data_id == p.safety_data_id) {
    return invalid(
        "status_data_id must differ from safety_data_id (a status frame must never "
        "pass as a safety frame)");
  }
  if (p.period_ms == 0 || p.period_ms > 1000) return invalid("period_ms must be 1..1000");
  if (p.max_command_age_ms < p.period_ms) {
    return invalid("max_command_age_ms (" + std::to_string(p.max_command_age_ms) +
                   ") must be at least period_ms (" + std::to_string(p.period_ms) + ")");
  }
  if (p.busoff_retry_ms == 0) return invalid("busoff_retry_ms must be at least 1");
  if (p.interface.empty() || p.interface.size() >= IFNAMSIZ) {
    return invalid("interface name must be 1..15 characters");
  }
  return {};
}

CanResult<std::unique_ptr<CanSafetyLink>> CanSafetyLink::open(const CanParams& params) {
  if (auto ok = validate(params); !ok) return Unexpected{ok.error()};
  CanSocketOptions options;
  options.receive_data_frames = false;
  options.receive_error_frames = true;
  options.sndbuf_bytes = static_cast<int>(params.sndbuf_bytes);
  options.nonblocking = true;
  auto socket = CanSocket::open(params.interface, options);
  if (!socket) return Unexpected{socket.error()};
  return open_on(std::move(*socket), params);
}

CanResult<std::unique_ptr<CanSafetyLink>> CanSafetyLink::open_on(CanSocket socket,
                                                                 const CanParams& params) {
  if (auto ok = validate(params); !ok) return Unexpected{ok.error()};
  return std::unique_ptr<CanSafetyLink>(new CanSafetyLink(std::move(socket), params));
}

CanSafetyLink::CanSafetyLink(CanSocket socket, const CanParams& params)
    : socket_(std::move(socket)), params_(params), counters_(std::make_unique<AtomicCounters>()) {}

CanSafetyLink::~CanSafetyLink() {
  stop();
}

CanStatus CanSafetyLink::start(std::function<void()> on_thread_start) {
  if (thread_.joinable()) return {};
  on_thread_start_ = std::move(on_thread_start);
  stop_requested_.store(false, std::memory_order_release);
  try {
    thread_ = std::thread([this] { run(); });
  } catch (const std::system_error& e) {
    return Unexpected{CanError{CanErrc::kThread, e.code().value(),
                               std::string("cannot start the CAN sender thread: ") + e.what()}};
  }
  return {};
}

void CanSafetyLink::stop() noexcept {
  stop_requested_.store(true, std::memory_order_release);
  wake_sender();
  if (thread_.joinable()) thread_.join();
}

LinkCounters CanSafetyLink::counters() const noexcept {
  const auto& a = *counters_;
  const auto r = [](const std::atomic<std::uint64_t>& c) {
    return c.load(std::memory_order_relaxed);
  };
  LinkCounters c;
  c.cycles = r(a.cycles);
  c.overruns = r(a.overruns);
  c.frames_sent = r(a.frames_sent);
  c.status_sent = r(a.status_sent);
  c.send_errors = r(a.send_errors);
  c.tx_queue_full = r(a.tx_queue_full);
  c.link_down = r(a.link_down);
  c.error_frames = r(a.error_frames);
  c.bus_off_events = r(a.bus_off_events);
  c.error_passive_events = r(a.error_passive_events);
  c.restarts = r(a.restarts);
  c.busoff_probes = r(a.busoff_probes);
  c.silent_no_command = r(a.silent_no_command);
  c.silent_unhealthy = r(a.silent_unhealthy);
  c.silent_too_old = r(a.silent_too_old);
  c.silent_future_stamp = r(a.silent_future_stamp);
  c.silent_bus_off = r(a.silent_bus_off);
  c.immediate_frames = r(a.immediate_frames);
  return c;
}

void CanSafetyLink::run() noexcept {
  if (on_thread_start_) on_thread_start_();
  const std::int64_t period = static_cast<std::int64_t>(params_.period_ms) * kNsPerMs;
  SendSchedule schedule(period, mono_now());
  std::uint32_t seen = change_seq_.load(std::memory_order_acquire);
  // A command published before start (the start-up STOP) goes out at once.
  bool check_change = true;
  while (!stop_requested_.load(std::memory_order_acquire)) {
    const MonoTimeNs now = mono_now();
    if (now >= schedule.next_deadline()) {
      // Woke after the following deadline: serve this one now and skip the missed ones, so a
      // stall never turns into a burst of frames.
      if (schedule.served_cyclic(now) > 0) bump(counters_->overruns);
      (void)cycle(now, /*immediate=*/false);
      continue;
    }
    if (check_change) {
      check_change = false;
      if (cycle(now, /*immediate=*/true)) {
        schedule.sent_immediately(now);
        continue;
      }
    }
    // Sleep until the cyclic deadline or a changed command (futex on change_seq_, absolute
    // CLOCK_MONOTONIC timeout). EAGAIN (it changed already), EINTR, ETIMEDOUT: loop.
    const timespec ts = to_timespec(schedule.next_deadline());
    (void)::syscall(SYS_futex, &change_seq_, FUTEX_WAIT_BITSET_PRIVATE, seen, &ts, nullptr,
                    FUTEX_BITSET_MATCH_ANY);
    const std::uint32_t current = change_seq_.load(std::memory_order_acquire);
    if (current != seen) {
      seen = current;
      check_change = true;
    }
  }
}

void CanSafetyLink::drain_error_frames(MonoTimeNs now) noexcept {
  CanFrame f;
  // Bounded: a flood of bus errors must not starve the cycle.
  for (int i = 0; i < 32; ++i) {
    const int err = socket_.receive(f, 0);
    if (err != 0) break;
    if (!f.error_frame) continue;
    bump(counters_->error_frames);
    const ErrorFrameInfo info = classify_error_frame(f);
    const BusState before = bus_state_.load(std::memory_order_relaxed);
    const BusState after = next_bus_state(before, info);
    if (info.bus_off && before != BusState::kBusOff) {
      bump(counters_->bus_off_events);
      bus_off_since_ns_ = now;
    }
    if (info.error_passive && before != BusState::kErrorPassive) {
      bump(counters_->error_passive_events);
    }
    if (before == BusState::kBusOff && after != BusState::kBusOff) bump(counters_->restarts);
    bus_state_.store(after, std::memory_order_release);
  }
}

void CanSafetyLink::count_send_error(int err) noexcept {
  bump(counters_->send_errors);
  if (err == ENOBUFS || err == EAGAIN) bump(counters_->tx_queue_full);
  if (err == ENETDOWN || err == ENXIO || err == ENODEV) bump(counters_->link_down);
}

bool CanSafetyLink::cycle(MonoTimeNs now, bool immediate) noexcept {
  if (immediate) {
    // Only a changed command that would be sent anyway goes out at once: silence and its
    // counters, bus-off carrier checks and the last decision stay with the cyclic cycles.
    const std::optional<CanCommand> peek = slot_.load();
    if (!peek || command_key(*peek) == sent_key_) return false;
  } else {
    bump(counters_->cycles);
  }
  drain_error_frames(now);

  if (!immediate && bus_state_.load(std::memory_order_relaxed) == BusState::kBusOff &&
      now - bus_off_since_ns_ >= static_cast<std::int64_t>(params_.busoff_retry_ms) * kNsPerMs) {
    // Carrier check instead of a probe frame: a frame sent during bus-off would wait in the
    // queue and reach the bus stale after the restart.
    bump(counters_->busoff_probes);
    bus_off_since_ns_ = now;
    ifreq ifr{};
    std::strncpy(ifr.ifr_name, socket_.info().name.c_str(), IFNAMSIZ - 1);
    if (::ioctl(socket_.fd(), SIOCGIFFLAGS, &ifr) == 0 && (ifr.ifr_flags & IFF_UP) &&
        (ifr.ifr_flags & IFF_RUNNING)) {
      bump(counters_->restarts);
      bus_state_.store(BusState::kErrorActive, std::memory_order_release);
    }
  }

  const std::optional<CanCommand> latest = slot_.load();
  const std::int64_t period = static_cast<std::int64_t>(params_.period_ms) * kNsPerMs;
  const SendDecision decision =
      decide_send(latest, now, static_cast<std::int64_t>(params_.max_command_age_ms) * kNsPerMs,
                  period, bus_state_.load(std::memory_order_relaxed) == BusState::kBusOff);
  if (immediate && decision != SendDecision::kSend) return false;
  if (!immediate) last_decision_.store(decision, std::memory_order_release);

  switch (decision) {
    case SendDecision::kSend:
      break;
    case SendDecision::kNoCommand:
      bump(counters_->silent_no_command);
      break;
    case SendDecision::kSourceUnhealthy:
      bump(counters_->silent_unhealthy);
      break;
    case SendDecision::kCommandTooOld:
      bump(counters_->silent_too_old);
      break;
    case SendDecision::kStampInFuture:
      bump(counters_->silent_future_stamp);
      break;
    case SendDecision::kBusOff:
      bump(counters_->silent_bus_off);
      break;
  }

  const std::uint8_t sent_counter = safety_counter_;
  bool sent = false;
  if (decision == SendDecision::kSend) {
    SafetyFrameData data = latest->frame;
    data.data_age_ms = latest->data_stamp_ns > 0
                           ? static_cast<double>(now - latest->data_stamp_ns) / kNsPerMs
                           : kInfinity;
    CanFrame frame;
    frame.id = params_.safety_can_id;
    frame.length = kFrameBytes;
    frame.data =
        encode_safety(data, safety_counter_, static_cast<std::uint16_t>(params_.safety_data_id));
    // Each cycle's frame is a new frame: the counter advances even when the send fails, so the
    // receiver sees the loss.
    safety_counter_ = static_cast<std::uint8_t>((safety_counter_ + 1) % kCounterModulo);
    if (const int err = socket_.send(frame); err == 0) {
      last_written_ns_.store(mono_now(), std::memory_order_release);
      bump(counters_->frames_sent);
      if (immediate) bump(counters_->immediate_frames);
    } else {
      count_send_error(err);
    }
    // Sent or lost, this command has had its frame: it is no longer "changed".
    sent_key_ = command_key(*latest);
    sent = true;
  }

  // The status frame goes on while the safety frame is silent for a reason the controller should
  // see (unhealthy, too old); never before the first command nor during bus-off.
  const bool status_useful =
      decision == SendDecision::kSend || decision == SendDecision::kSourceUnhealthy ||
      decision == SendDecision::kCommandTooOld || decision == SendDecision::kStampInFuture;
  if (params_.status_enabled && status_useful && latest) {
    StatusFrameData status = latest->status;
    status.command_age_ms = static_cast<double>(now - latest->stamp_ns) / kNsPerMs;
    if (!latest->source_healthy && status.health == HealthState::kOk) {
      status.health = HealthState::kFault;
    }
    status.safety_counter = sent_counter;
    status.unsafe_for_robot_use = status.unsafe_for_robot_use || unsafe_for_robot_use_;
    CanFrame frame;
    frame.id = params_.status_can_id;
    frame.length = kFrameBytes;
    frame.data =
        encode_status(status, status_counter_, static_cast<std::uint16_t>(params_.status_data_id));
    status_counter_ = static_cast<std::uint8_t>((status_counter_ + 1) % kCounterModulo);
    if (const int err = socket_.send(frame); err == 0) {
      bump(counters_->status_sent);
    } else {
      count_send_error(err);
    }
  }
  return sent;
}

}  // namespace safetrack::ipc::can
