#pragma once
// The safety frames safetrack sends on classic CAN (docs/CAN.md has the byte-by-byte layout).
// Pure code: no I/O, no clocks; the sender and every receiver (tests, safetrack-can-decode, a
// safety controller's reference implementation) share it.
//
// Protection against the IEC 61784-3 error classes, in the style of AUTOSAR E2E profile 2:
//  - CRC-8H2F (poly 0x2F, init 0xFF, final XOR 0xFF) over the 16-bit data id (low byte first)
//    and then payload bytes 1..7: corruption, and masquerade/addressing (a frame with another
//    data id fails the CRC even if it carries the right CAN id);
//  - a 4-bit alive counter 0..15 that wraps (profile 2 range): repetition, wrong sequence, loss;
//  - timeout supervision of the cyclic frame by the receiver (FrameChecker): delay, loss.
//
// Every conversion from a physical value to a frame field rounds towards the safe side: speed
// scale, distance and time to collision down, data age up; NaN encodes as the most restrictive
// value.
#include <array>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>
#include <string_view>

#include "safetrack/core/expected.hpp"
#include "safetrack/core/types.hpp"
#include "safetrack/ipc/dds/messages.hpp"

namespace safetrack::ipc::can {

// The CAN frame carries the same command as the DDS topic safetrack/safety_command: the very same
// enumerations, so their values cannot drift apart.
using dds::fault_bit;
using dds::HealthState;
using dds::SafetyCommandKind;
using dds::SafetyReason;

inline constexpr double kInfinity = std::numeric_limits<double>::infinity();

/// Payload bytes of one classic CAN frame (DLC 8).
inline constexpr std::size_t kFrameBytes = 8;
using FrameBytes = std::array<std::uint8_t, kFrameBytes>;

/// Alive counters count 0, 1, ..., 15, 0, ... (AUTOSAR E2E profile 2 range).
inline constexpr std::uint8_t kCounterModulo = 16;

// ---------------------------------------------------------------------------------------------
// CRC-8H2F

/// CRC-8H2F (AUTOSAR "CRC8H2F"): poly 0x2F, init 0xFF, no reflection, final XOR 0xFF.
/// Check value: crc8h2f("123456789") == 0xDF.
std::uint8_t crc8h2f(std::span<const std::uint8_t> data) noexcept;

/// The frame CRC (byte 0): CRC-8H2F over data_id low byte, data_id high byte, frame[1..7].
std::uint8_t frame_crc(std::uint16_t data_id, const FrameBytes& frame) noexcept;

// ---------------------------------------------------------------------------------------------
// Field encodings (exposed for tests and for receivers written from this header)

/// Speed scale: 1/250 steps, 0..250 (250 = 1.0); 251..255 are invalid.
inline constexpr std::uint8_t kSpeedScaleSteps = 250;
/// Minimum distance: centimetres, 0..65534 (655.34 m and more saturate to 65534);
/// 0xFFFF = nothing in range.
inline constexpr std::uint16_t kDistanceNone = 0xFFFF;
inline constexpr std::uint16_t kDistanceMaxCm = 0xFFFE;
/// Time to collision: 50 ms steps, 0..254 (12.7 s and more saturate to 254);
/// 0xFF = not approaching.
inline constexpr std::uint8_t kTtcNone = 0xFF;
inline constexpr std::uint8_t kTtcMaxSteps = 0xFE;
inline constexpr double kTtcStepS = 0.05;
/// Data age: milliseconds, 0..254; 0xFF = 255 ms or older, or unknown (no sensor data).
inline constexpr std::uint8_t kAgeUnknown = 0xFF;
inline constexpr std::uint8_t kAgeMaxMs = 0xFE;
/// Status frame command age: milliseconds, 0..65534; 0xFFFF = 65.535 s or older, or unknown.
inline constexpr std::uint16_t kLongAgeUnknown = 0xFFFF;

std::uint8_t encode_speed_scale(double scale) noexcept;
std::uint16_t encode_distance_cm(double metres) noexcept;
std::uint8_t encode_ttc(double seconds) noexcept;
std::uint8_t encode_age_ms(double milliseconds) noexcept;
std::uint16_t encode_long_age_ms(double milliseconds) noexcept;

/// The fault bits the safety frame carries: fault_bit(r) for r = kTrack .. kInternalFault
/// (bits 1..9). Bit 0 (kNone) and bits above 9 are not carried.
inline constexpr std::uint32_t kCarriedFaultBits = 0x3FEU;

// ---------------------------------------------------------------------------------------------
// Safety frame (default CAN id 0x0A0)

/// What one safety frame says. Defaults are the fail-safe command.
struct SafetyFrameData {
  SafetyCommandKind command{SafetyCommandKind::kProtectiveStop};
  double speed_scale{0.0};                ///< allowed fraction of the commanded speed, 0..1
  double min_distance_m{kInfinity};       ///< +inf when nothing in range [m]
  double time_to_collision_s{kInfinity};  ///< +inf when not approaching [s]
  /// Age of the oldest sensor data behind the command when the frame was sent [ms]; +inf when
  /// unknown. The sender fills it at send time.
  double data_age_ms{kInfinity};
  std::uint32_t fault_bits{0};  ///< fault_bit(r) for every active reason r (kCarriedFaultBits)
  friend bool operator==(const SafetyFrameData&, const SafetyFrameData&) = default;
};

/// A decoded safety frame: the values as the frame carries them (quantised) and its counter.
struct DecodedSafetyFrame {
  SafetyFrameData data;
  std::uint8_t counter{0};  ///< alive counter, 0..15
};

enum class DecodeError : std::uint8_t {
  kWrongLength,        ///< DLC is not 8
  kCrcMismatch,        ///< byte 0 is not the CRC of data id + bytes 1..7 (corrupted or wrong id)
  kReservedBits,       ///< a reserved bit is set
  kInvalidCommand,     ///< command field 3
  kInvalidSpeedScale,  ///< speed scale above 250
  kInconsistent,       ///< protective stop with a speed scale above 0
  kInvalidHealth,      ///< status frame health field 3
};
std::string_view to_string(DecodeError error) noexcept;

/// Encodes `data` with alive counter `counter` (taken modulo 16) and the CRC over `data_id`.
/// A protective stop always encodes speed scale 0.
FrameBytes encode_safety(const SafetyFrameData& data, std::uint8_t counter,
                         std::uint16_t data_id) noexcept;

/// Decodes and checks one safety frame (length, CRC, field ranges). Sequence and timing are the
/// FrameChecker's job.
Expected<DecodedSafetyFrame, DecodeError> decode_safety(std::span<const std::uint8_t> bytes,
                                                        std::uint16_t data_id) noexcept;

// ---------------------------------------------------------------------------------------------
// Status frame (default CAN id 0x0A1): diagnostics for the controller's log and HMI. It is not
// needed to act on the safety frame, and is never a reason to allow motion.

struct StatusFrameData {
  HealthState health{HealthState::kFault};  ///< daemon health (as topic safetrack/health)
  std::uint8_t sensors_configured{0};       ///< bit i = configured sensor i exists
  std::uint8_t sensors_ok{0};               ///< bit i = sensor i delivered fresh data
  double command_age_ms{kInfinity};  ///< age of the command at send time [ms]; sender fills it
  SafetyReason reason{SafetyReason::kStartup};  ///< main reason of the current command
  /// Alive counter of the safety frame sent in the same cycle (0..15); the sender fills it.
  std::uint8_t safety_counter{0};
  /// The daemon runs with safety.unsafe_for_robot_use: its output must not guard people.
  bool unsafe_for_robot_use{false};
  friend bool operator==(const StatusFrameData&, const StatusFrameData&) = default;
};

struct DecodedStatusFrame {
  StatusFrameData data;
  std::uint8_t counter{0};
};

FrameBytes encode_status(const StatusFrameData& data, std::uint8_t counter,
                         std::uint16_t data_id) noexcept;
Expected<DecodedStatusFrame, DecodeError> decode_status(std::span<const std::uint8_t> bytes,
                                                        std::uint16_t data_id) noexcept;

/// Short name of a command as used in docs and tool output: "run", "slow", "protective_stop".
std::string_view command_name(SafetyCommandKind command) noexcept;
/// Short name of a reason: "none", "track", ..., "internal_fault".
std::string_view reason_name(SafetyReason reason) noexcept;

/// The safety frame of a DDS safety command (fault bits, distances and scale as they are;
/// data_age_ms is left +inf for the sender to fill).
inline SafetyFrameData to_safety_frame(const dds::SafetyCommandData& cmd) noexcept {
  SafetyFrameData f;
  f.command = cmd.command;
  f.speed_scale = cmd.speed_scale;
  f.min_distance_m = cmd.min_distance_m;
  f.time_to_collision_s = cmd.time_to_collision_s;
  f.fault_bits = cmd.fault_bits;
  return f;
}

// ---------------------------------------------------------------------------------------------
// Receiver-side supervision

struct FrameCheckerParams {
  std::uint16_t data_id{0x5354};
  /// No usable frame for longer than this means the safe state [ns]. Recommended: 3 periods.
  std::int64_t timeout_ns{60'000'000};
  /// How many frames may be lost between two accepted frames (counter delta up to
  /// max_lost + 1) before the sequence counts as wrong.
  std::uint8_t max_lost{2};
};

enum class FrameStatus : std::uint8_t {
  kOk,             ///< valid and the next in sequence: usable
  kOkSomeLost,     ///< valid, 1..max_lost frames lost before it: usable, loss counted
  kInitial,        ///< valid, first frame since start: not usable yet (needs one more in sequence)
  kRepeated,       ///< same counter as the previous frame: repetition, discarded
  kWrongSequence,  ///< counter jumped by more than max_lost + 1: discarded, re-synchronising
  kDelayed,        ///< valid, but more than timeout after the previous one: re-synchronising
  kCorrupted,      ///< failed decode_safety (length, CRC, field range): discarded
};
std::string_view to_string(FrameStatus status) noexcept;

struct FrameCheck {
  FrameStatus status{FrameStatus::kCorrupted};
  DecodeError decode_error{DecodeError::kWrongLength};  ///< meaningful for kCorrupted only
  DecodedSafetyFrame frame;                             ///< meaningful unless kCorrupted
  std::uint8_t lost{0};     ///< frames lost before this one (kOkSomeLost)
  std::int64_t gap_ns{-1};  ///< since the previous valid frame; -1 for the first one
  bool usable() const noexcept {
    return status == FrameStatus::kOk || status == FrameStatus::kOkSomeLost;
  }
};

struct FrameCheckerCounters {
  std::uint64_t frames{0};
  std::uint64_t usable{0};
  std::uint64_t corrupted{0};
  std::uint64_t repeated{0};
  std::uint64_t wrong_sequence{0};
  std::uint64_t lost{0};  ///< frames lost, summed over kOkSomeLost
  std::uint64_t delayed{0};
};

/// What a receiver of the safety frame must do, as a class: feed every frame with its receive
/// time, act on the command only while link_ok(now), else go to the safe state.
///
/// Rules: a frame is discarded when corrupted, repeated or out of sequence. The first valid frame
/// after start, after a wrong sequence and after a timeout is only a reference: the command is
/// usable from the next frame in sequence on. The link is ok while the last usable frame is at
/// most timeout_ns old.
class FrameChecker {
 public:
  explicit FrameChecker(const FrameCheckerParams& params = {}) noexcept : params_(params) {}

  FrameCheck on_frame(std::span<const std::uint8_t> bytes, MonoTimeNs rx_ns) noexcept;

  /// True while synchronised and the last usable frame is no older than timeout_ns.
  bool link_ok(MonoTimeNs now_ns) const noexcept;
  /// The last usable frame (valid only if one was seen).
  const DecodedSafetyFrame& last_usable() const noexcept { return last_usable_; }
  bool has_usable() const noexcept { return last_usable_ns_.has_value; }
  const FrameCheckerCounters& counters() const noexcept { return counters_; }
  const FrameCheckerParams& params() const noexcept { return params_; }

 private:
  struct OptionalTime {
    bool has_value{false};
    MonoTimeNs ns{0};
  };
  FrameCheckerParams params_;
  FrameCheckerCounters counters_;
  bool synced_{false};
  std::uint8_t last_counter_{0};
  OptionalTime last_valid_ns_;   ///< receive time of the last valid (not corrupted) frame
  OptionalTime last_usable_ns_;  ///< receive time of the last usable frame
  DecodedSafetyFrame last_usable_;
};

}  // namespace safetrack::ipc::can
