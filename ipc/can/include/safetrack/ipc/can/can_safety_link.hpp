#pragma once
// CanSafetyLink: the cyclic sender of the safety frame (docs/CAN.md).
//
//   fusion thread                     sender thread (period_ms, absolute deadlines)
//   link.publish(cmd)  ──latest──►    cmd = slot.load()
//   (lock-free, never blocks)  value  decide_send(cmd, now): healthy? fresh? bus not off?
//                               slot  yes: encode + non-blocking send; no: send NOTHING
//   changed? ──futex wake──►          a changed command (kind, speed scale byte, reason) goes
//                                     out at once; the next cyclic frame one period after it
//                                     (SendSchedule), so no gap exceeds the period
//
// "De-energise to trip": the sender never invents a command. When the source is unhealthy, the
// latest command is older than max_command_age_ms, there is none yet, or the bus is off, it stays
// silent and the safety controller's timeout stops the robot.
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string_view>
#include <thread>
#include <type_traits>

#include "safetrack/core/types.hpp"
#include "safetrack/ipc/can/can_params.hpp"
#include "safetrack/ipc/can/can_socket.hpp"
#include "safetrack/ipc/can/frame_codec.hpp"
#include "safetrack/ipc/can/latest_value.hpp"

namespace safetrack::ipc::can {

/// What the fusion thread hands to the link each cycle.
struct CanCommand {
  SafetyFrameData frame;        ///< data_age_ms is ignored: the sender fills it at send time
  MonoTimeNs stamp_ns{0};       ///< when the command was decided (host monotonic) [ns]
  MonoTimeNs data_stamp_ns{0};  ///< oldest sensor data the decision used [ns], 0 if none
  /// The producer's own verdict on its inputs and itself; false = do not send.
  bool source_healthy{false};
  StatusFrameData status;  ///< command_age_ms and safety_counter are filled by the sender
};
static_assert(std::is_trivially_copyable_v<CanCommand>);

/// The command of a DDS safety command; `source_healthy` is the daemon's health verdict.
inline CanCommand to_can_command(const dds::SafetyCommandData& cmd, bool source_healthy,
                                 HealthState health = HealthState::kOk) noexcept {
  CanCommand c;
  c.frame = to_safety_frame(cmd);
  c.stamp_ns = cmd.stamp_ns;
  c.data_stamp_ns = cmd.data_stamp_ns;
  c.source_healthy = source_healthy;
  c.status.health = health;
  c.status.reason = cmd.reason;
  return c;
}

/// Why a cycle sent its frame or stayed silent.
enum class SendDecision : std::uint8_t {
  kSend,
  kNoCommand,        ///< nothing published yet (or no consistent copy)
  kSourceUnhealthy,  ///< source_healthy was false
  kCommandTooOld,    ///< now - stamp_ns > max_command_age_ms
  kStampInFuture,    ///< stamp_ns more than one period after now: clock trouble, fail-safe
  kBusOff,           ///< controller bus-off and not yet restarted
};
std::string_view to_string(SendDecision decision) noexcept;

/// The pure decision of one cycle (exposed so it can be tested without a socket).
SendDecision decide_send(const std::optional<CanCommand>& latest, MonoTimeNs now_ns,
                         std::int64_t max_age_ns, std::int64_t period_ns, bool bus_off) noexcept;

/// Checks CanParams beyond their bounds (distinct ids, age not shorter than a period).
CanStatus validate(const CanParams& params);

/// What makes a command "changed" for the sender: its kind, its speed scale as the frame carries
/// it (one byte: changes below the frame's resolution are not changes) and its main reason.
std::uint32_t command_key(const CanCommand& command) noexcept;

/// The sender's timetable, pure (tested without a thread): cyclic deadlines one period apart on
/// an absolute grid, and after a frame sent at once for a changed command the next cyclic
/// deadline is one period after that frame. So the scheduled time between two consecutive
/// frames never exceeds the period, and a stall never turns into a burst (missed deadlines are
/// skipped, and counted).
class SendSchedule {
 public:
  SendSchedule(std::int64_t period_ns, MonoTimeNs start_ns) noexcept
      : period_ns_(period_ns), next_ns_(start_ns + period_ns) {}
  /// When the next cyclic frame is due.
  [[nodiscard]] MonoTimeNs next_deadline() const noexcept { return next_ns_; }
  /// The cyclic deadline was served at `now` (>= next_deadline()): the next is one period on,
  /// past `now`. @return deadlines skipped because `now` was already past them.
  std::uint64_t served_cyclic(MonoTimeNs now) noexcept {
    std::uint64_t missed = 0;
    if (now - next_ns_ >= period_ns_) {
      missed = static_cast<std::uint64_t>((now - next_ns_) / period_ns_);
      next_ns_ += static_cast<std::int64_t>(missed) * period_ns_;
    }
    next_ns_ += period_ns_;
    return missed;
  }
  /// A frame went out at `now` before the cyclic deadline (a changed command): the next cyclic
  /// one is due one period after it.
  void sent_immediately(MonoTimeNs now) noexcept { next_ns_ = now + period_ns_; }

 private:
  std::int64_t period_ns_;
  MonoTimeNs next_ns_;
};

struct LinkCounters {
  std::uint64_t cycles{0};
  std::uint64_t overruns{0};       ///< cycles that woke after the next deadline had passed
  std::uint64_t frames_sent{0};    ///< safety frames accepted by the socket
  std::uint64_t status_sent{0};    ///< status frames accepted by the socket
  std::uint64_t send_errors{0};    ///< every failed send (the kinds below included)
  std::uint64_t tx_queue_full{0};  ///< ENOBUFS (device queue full) or EAGAIN (socket buffer)
  std::uint64_t link_down{0};      ///< ENETDOWN / ENXIO: interface went down
  std::uint64_t error_frames{0};
  std::uint64_t bus_off_events{0};
  std::uint64_t error_passive_events{0};
  std::uint64_t restarts{0};       ///< bus-off ended (CAN_ERR_RESTARTED or carrier back)
  std::uint64_t busoff_probes{0};  ///< carrier checks (SIOCGIFFLAGS) while bus-off
  std::uint64_t silent_no_command{0};
  std::uint64_t silent_unhealthy{0};
  std::uint64_t silent_too_old{0};
  std::uint64_t silent_future_stamp{0};
  std::uint64_t silent_bus_off{0};
  /// Safety frames sent at once for a changed command (before the cyclic deadline); they are
  /// part of frames_sent, not of cycles.
  std::uint64_t immediate_frames{0};
};

class CanSafetyLink {
 public:
  /// Validates `params`, opens a raw CAN socket on params.interface (checks it exists, is CAN,
  /// up and running), sets a minimal SO_SNDBUF and the error-frame filter. Does not start the
  /// sender thread. On a kernel without CAN: CanErrc::kNoCanSupport (errno EAFNOSUPPORT).
  static CanResult<std::unique_ptr<CanSafetyLink>> open(const CanParams& params);
  /// Same with an already open socket (tests: one end of an AF_UNIX datagram pair).
  static CanResult<std::unique_ptr<CanSafetyLink>> open_on(CanSocket socket,
                                                           const CanParams& params);

  ~CanSafetyLink();  ///< stops the thread
  CanSafetyLink(const CanSafetyLink&) = delete;
  CanSafetyLink& operator=(const CanSafetyLink&) = delete;

  /// Starts the sender thread; `on_thread_start` runs first in it (thread name, scheduling
  /// policy, affinity: the daemon's apply_thread_policy).
  CanStatus start(std::function<void()> on_thread_start = {});
  /// Stops and joins the sender thread (idempotent). Afterwards nothing is sent.
  void stop() noexcept;

  /// Hands the latest command to the sender. Lock-free, allocation-free, from any thread. A
  /// command whose command_key differs from the previous one wakes the sender (one FUTEX_WAKE,
  /// never blocking), which sends it at once.
  void publish(const CanCommand& command) noexcept;
  /// Every status frame from now on says the source runs with safety.unsafe_for_robot_use,
  /// whatever the published commands carry. Call before start().
  void mark_unsafe_for_robot_use() noexcept { unsafe_for_robot_use_ = true; }

  LinkCounters counters() const noexcept;
  BusState bus_state() const noexcept { return bus_state_.load(std::memory_order_acquire); }
  /// Decision of the most recent cycle.
  SendDecision last_decision() const noexcept {
    return last_decision_.load(std::memory_order_acquire);
  }
  const InterfaceInfo& interface_info() const noexcept { return socket_.info(); }
  const CanParams& params() const noexcept { return params_; }
  /// CLOCK_MONOTONIC when the socket last accepted a safety frame (send returned), 0 if never.
  MonoTimeNs last_frame_written_ns() const noexcept {
    return last_written_ns_.load(std::memory_order_acquire);
  }

 private:
  CanSafetyLink(CanSocket socket, const CanParams& params);
  void run() noexcept;
  /// One cyclic cycle (immediate = false), or an attempt to send a changed command at once
  /// (immediate = true: nothing happens, nothing is counted, unless it is changed against the
  /// last frame sent and decide_send says send). @return whether a safety frame was sent.
  bool cycle(MonoTimeNs now, bool immediate) noexcept;
  void wake_sender() noexcept;
  void drain_error_frames(MonoTimeNs now) noexcept;
  void count_send_error(int err) noexcept;

  struct AtomicCounters;

  CanSocket socket_;
  CanParams params_;
  LatestValue<CanCommand> slot_;
  std::unique_ptr<AtomicCounters> counters_;
  std::atomic<BusState> bus_state_{BusState::kErrorActive};
  std::atomic<SendDecision> last_decision_{SendDecision::kNoCommand};
  std::atomic<bool> stop_requested_{false};
  /// Bumped by publish() on a changed command (and by stop()): the sender's futex word.
  std::atomic<std::uint32_t> change_seq_{0};
  std::atomic<std::uint32_t> published_key_{0xFFFFFFFFU};  ///< command_key of the last publish
  std::atomic<MonoTimeNs> last_written_ns_{0};
  std::thread thread_;
  std::function<void()> on_thread_start_;
  // Sender-thread state.
  std::uint8_t safety_counter_{0};
  std::uint8_t status_counter_{0};
  MonoTimeNs bus_off_since_ns_{0};
  std::uint32_t sent_key_{0xFFFFFFFFU};  ///< command_key of the last safety frame sent
  bool unsafe_for_robot_use_{false};     ///< set before start(), read by the sender thread
};

}  // namespace safetrack::ipc::can
