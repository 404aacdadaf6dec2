#include "safetrack/ipc/can/frame_codec.hpp"

#include <cmath>

namespace safetrack::ipc::can {
namespace {

constexpr std::array<std::uint8_t, 256> make_crc8h2f_table() {
  std::array<std::uint8_t, 256> table{};
  for (unsigned i = 0; i < 256; ++i) {
    unsigned crc = i;
    for (int bit = 0; bit < 8; ++bit) {
      crc = (crc & 0x80U) ? ((crc << 1) ^ 0x2FU) : (crc << 1);
    }
    table[i] = static_cast<std::uint8_t>(crc & 0xFFU);
  }
  return table;
}
constexpr auto kCrcTable = make_crc8h2f_table();

constexpr std::uint8_t crc_update(std::uint8_t crc, std::uint8_t byte) {
  return kCrcTable[crc ^ byte];
}

// Absorbs the floating-point error of products like 0.3 * 250 = 74.99999999999999 so that exact
// step values encode as themselves; far below every field's resolution.
constexpr double kRoundingSlack = 1e-9;

// Byte 1 of the safety frame.
constexpr std::uint8_t kCounterMask = 0x0F;
constexpr unsigned kCommandShift = 4;
constexpr std::uint8_t kCommandMask = 0x30;
constexpr std::uint8_t kInternalFaultBit = 0x40;  // fault_bit(kInternalFault) = bit 9
constexpr std::uint8_t kSafetyReserved = 0x80;
// Byte 1 of the status frame.
constexpr unsigned kHealthShift = 4;
constexpr std::uint8_t kHealthMask = 0x30;
constexpr std::uint8_t kUnsafeForRobotUseBit = 0x40;
constexpr std::uint8_t kStatusReserved = 0x80;

constexpr unsigned kInternalFaultReasonBit = 9;

void put_u16(FrameBytes& f, std::size_t at, std::uint16_t v) {
  f[at] = static_cast<std::uint8_t>(v & 0xFFU);
  f[at + 1] = static_cast<std::uint8_t>(v >> 8);
}
std::uint16_t get_u16(std::span<const std::uint8_t> b, std::size_t at) {
  return static_cast<std::uint16_t>(b[at] | (b[at + 1] << 8));
}

FrameBytes to_frame(std::span<const std::uint8_t> bytes) {
  FrameBytes f{};
  for (std::size_t i = 0; i < kFrameBytes; ++i) f[i] = bytes[i];
  return f;
}

}  // namespace

std::uint8_t crc8h2f(std::span<const std::uint8_t> data) noexcept {
  std::uint8_t crc = 0xFF;
  for (std::uint8_t b : data) crc = crc_update(crc, b);
  return static_cast<std::uint8_t>(crc ^ 0xFFU);
}

std::uint8_t frame_crc(std::uint16_t data_id, const FrameBytes& frame) noexcept {
  std::uint8_t crc = 0xFF;
  crc = crc_update(crc, static_cast<std::uint8_t>(data_id & 0xFFU));
  crc = crc_update(crc, static_cast<std::uint8_t>(data_id >> 8));
  for (std::size_t i = 1; i < kFrameBytes; ++i) crc = crc_update(crc, frame[i]);
  return static_cast<std::uint8_t>(crc ^ 0xFFU);
}

std::uint8_t encode_speed_scale(double scale) noexcept {
  if (!(scale > 0.0)) return 0;  // NaN, negative, zero
  if (scale >= 1.0) return kSpeedScaleSteps;
  return static_cast<std::uint8_t>(std::floor(scale * kSpeedScaleSteps + kRoundingSlack));
}

std::uint16_t encode_distance_cm(double metres) noexcept {
  if (std::isinf(metres) && metres > 0.0) return kDistanceNone;
  if (!(metres > 0.0)) return 0;  // NaN, negative
  const double cm = std::floor(metres * 100.0 + kRoundingSlack);
  if (cm >= kDistanceMaxCm) return kDistanceMaxCm;
  return static_cast<std::uint16_t>(cm);
}

std::uint8_t encode_ttc(double seconds) noexcept {
  if (std::isinf(seconds) && seconds > 0.0) return kTtcNone;
  if (!(seconds > 0.0)) return 0;
  const double steps = std::floor(seconds / kTtcStepS + kRoundingSlack);
  if (steps >= kTtcMaxSteps) return kTtcMaxSteps;
  return static_cast<std::uint8_t>(steps);
}

std::uint8_t encode_age_ms(double milliseconds) noexcept {
  if (std::isnan(milliseconds)) return kAgeUnknown;
  if (milliseconds <= 0.0) return 0;
  const double ms = std::ceil(milliseconds - kRoundingSlack);
  if (ms > kAgeMaxMs) return kAgeUnknown;
  return static_cast<std::uint8_t>(ms);
}

std::uint16_t encode_long_age_ms(double milliseconds) noexcept {
  if (std::isnan(milliseconds)) return kLongAgeUnknown;
  if (milliseconds <= 0.0) return 0;
  const double ms = std::ceil(milliseconds - kRoundingSlack);
  if (ms >= kLongAgeUnknown) return kLongAgeUnknown;
  return static_cast<std::uint16_t>(ms);
}

std::string_view to_string(DecodeError error) noexcept {
  switch (error) {
    case DecodeError::kWrongLength:
      return "wrong_length";
    case DecodeError::kCrcMismatch:
      return "crc_mismatch";
    case DecodeError::kReservedBits:
      return "reserved_bits";
    case DecodeError::kInvalidCommand:
      return "invalid_command";
    case DecodeError::kInvalidSpeedScale:
      return "invalid_speed_scale";
    case DecodeError::kInconsistent:
      return "inconsistent";
    case DecodeError::kInvalidHealth:
      return "invalid_health";
  }
  return "unknown";
}

FrameBytes encode_safety(const SafetyFrameData& data, std::uint8_t counter,
                         std::uint16_t data_id) noexcept {
  FrameBytes f{};
  auto command = static_cast<std::uint8_t>(data.command);
  if (command > static_cast<std::uint8_t>(SafetyCommandKind::kProtectiveStop)) {
    command = static_cast<std::uint8_t>(SafetyCommandKind::kProtectiveStop);
  }
  const bool stop = command == static_cast<std::uint8_t>(SafetyCommandKind::kProtectiveStop);
  f[1] = static_cast<std::uint8_t>((counter % kCounterModulo) | (command << kCommandShift));
  // Reasons from internal_fault (9) on have no bit of their own in the safety frame: they all set
  // internal_fault, and the status frame names the main one.
  if (data.fault_bits >> kInternalFaultReasonBit) f[1] |= kInternalFaultBit;
  f[2] = stop ? 0 : encode_speed_scale(data.speed_scale);
  put_u16(f, 3, encode_distance_cm(data.min_distance_m));
  f[5] = encode_ttc(data.time_to_collision_s);
  f[6] = encode_age_ms(data.data_age_ms);
  f[7] = static_cast<std::uint8_t>((data.fault_bits >> 1) & 0xFFU);  // reasons 1..8
  f[0] = frame_crc(data_id, f);
  return f;
}

Expected<DecodedSafetyFrame, DecodeError> decode_safety(std::span<const std::uint8_t> bytes,
                                                        std::uint16_t data_id) noexcept {
  if (bytes.size() != kFrameBytes) return Unexpected{DecodeError::kWrongLength};
  const FrameBytes f = to_frame(bytes);
  if (frame_crc(data_id, f) != f[0]) return Unexpected{DecodeError::kCrcMismatch};
  if (f[1] & kSafetyReserved) return Unexpected{DecodeError::kReservedBits};
  const unsigned command = (f[1] & kCommandMask) >> kCommandShift;
  if (command > static_cast<unsigned>(SafetyCommandKind::kProtectiveStop)) {
    return Unexpected{DecodeError::kInvalidCommand};
  }
  if (f[2] > kSpeedScaleSteps) return Unexpected{DecodeError::kInvalidSpeedScale};
  DecodedSafetyFrame out;
  out.counter = f[1] & kCounterMask;
  SafetyFrameData& d = out.data;
  d.command = static_cast<SafetyCommandKind>(command);
  if (d.command == SafetyCommandKind::kProtectiveStop && f[2] != 0) {
    return Unexpected{DecodeError::kInconsistent};
  }
  d.speed_scale = f[2] / static_cast<double>(kSpeedScaleSteps);
  const std::uint16_t cm = get_u16(bytes, 3);
  d.min_distance_m = cm == kDistanceNone ? kInfinity : cm / 100.0;
  d.time_to_collision_s = f[5] == kTtcNone ? kInfinity : f[5] * kTtcStepS;
  d.data_age_ms = f[6] == kAgeUnknown ? kInfinity : static_cast<double>(f[6]);
  d.fault_bits = static_cast<std::uint32_t>(f[7]) << 1;
  if (f[1] & kInternalFaultBit) d.fault_bits |= std::uint32_t{1} << kInternalFaultReasonBit;
  return out;
}

FrameBytes encode_status(const StatusFrameData& data, std::uint8_t counter,
                         std::uint16_t data_id) noexcept {
  FrameBytes f{};
  auto health = static_cast<std::uint8_t>(data.health);
  if (health > static_cast<std::uint8_t>(HealthState::kFault)) {
    health = static_cast<std::uint8_t>(HealthState::kFault);
  }
  f[1] = static_cast<std::uint8_t>((counter % kCounterModulo) | (health << kHealthShift) |
                                   (data.unsafe_for_robot_use ? kUnsafeForRobotUseBit : 0U));
  f[2] = data.sensors_configured;
  f[3] = data.sensors_ok;
  put_u16(f, 4, encode_long_age_ms(data.command_age_ms));
  f[6] = static_cast<std::uint8_t>(data.reason);
  f[7] = static_cast<std::uint8_t>(data.safety_counter % kCounterModulo);
  f[0] = frame_crc(data_id, f);
  return f;
}

Expected<DecodedStatusFrame, DecodeError> decode_status(std::span<const std::uint8_t> bytes,
                                                        std::uint16_t data_id) noexcept {
  if (bytes.size() != kFrameBytes) return Unexpected{DecodeError::kWrongLength};
  const FrameBytes f = to_frame(bytes);
  if (frame_crc(data_id, f) != f[0]) return Unexpected{DecodeError::kCrcMismatch};
  if ((f[1] & kStatusReserved) || (f[7] & 0xF0U)) return Unexpected{DecodeError::kReservedBits};
  const unsigned health = (f[1] & kHealthMask) >> kHealthShift;
  if (health > static_cast<unsigned>(HealthState::kFault)) {
    return Unexpected{DecodeError::kInvalidHealth};
  }
  DecodedStatusFrame out;
  out.counter = f[1] & kCounterMask;
  out.data.health = static_cast<HealthState>(health);
  out.data.unsafe_for_robot_use = (f[1] & kUnsafeForRobotUseBit) != 0;
  out.data.sensors_configured = f[2];
  out.data.sensors_ok = f[3];
  const std::uint16_t age = get_u16(bytes, 4);
  out.data.command_age_ms = age == kLongAgeUnknown ? kInfinity : static_cast<double>(age);
  out.data.reason = static_cast<SafetyReason>(f[6]);
  out.data.safety_counter = f[7];
  return out;
}

// One spelling of the names for DDS, CAN tools and logs: the DDS message module's.
std::string_view command_name(SafetyCommandKind command) noexcept {
  return dds::to_string(command);
}

std::string_view reason_name(SafetyReason reason) noexcept {
  return dds::to_string(reason);
}

std::string_view to_string(FrameStatus status) noexcept {
  switch (status) {
    case FrameStatus::kOk:
      return "ok";
    case FrameStatus::kOkSomeLost:
      return "ok_some_lost";
    case FrameStatus::kInitial:
      return "initial";
    case FrameStatus::kRepeated:
      return "repeated";
    case FrameStatus::kWrongSequence:
      return "wrong_sequence";
    case FrameStatus::kDelayed:
      return "delayed";
    case FrameStatus::kCorrupted:
      return "corrupted";
  }
  return "unknown";
}

FrameCheck FrameChecker::on_frame(std::span<const std::uint8_t> bytes, MonoTimeNs rx_ns) noexcept {
  FrameCheck check;
  ++counters_.frames;
  auto decoded = decode_safety(bytes, params_.data_id);
  if (!decoded) {
    check.status = FrameStatus::kCorrupted;
    check.decode_error = decoded.error();
    ++counters_.corrupted;
    return check;
  }
  check.frame = *decoded;
  if (last_valid_ns_.has_value) check.gap_ns = rx_ns - last_valid_ns_.ns;

  const auto accept_as_reference = [&](FrameStatus status) {
    check.status = status;
    synced_ = false;
    last_counter_ = check.frame.counter;
    last_valid_ns_ = {true, rx_ns};
  };

  if (!last_valid_ns_.has_value) {
    accept_as_reference(FrameStatus::kInitial);
    return check;
  }
  if (check.gap_ns > params_.timeout_ns) {
    ++counters_.delayed;
    accept_as_reference(FrameStatus::kDelayed);
    return check;
  }
  const auto delta = static_cast<std::uint8_t>(
      (check.frame.counter + kCounterModulo - last_counter_) % kCounterModulo);
  if (delta == 0) {
    check.status = FrameStatus::kRepeated;
    ++counters_.repeated;
    return check;  // discarded: the reference stays the earlier frame
  }
  if (delta > params_.max_lost + 1) {
    ++counters_.wrong_sequence;
    accept_as_reference(FrameStatus::kWrongSequence);
    return check;
  }
  check.lost = static_cast<std::uint8_t>(delta - 1);
  check.status = check.lost == 0 ? FrameStatus::kOk : FrameStatus::kOkSomeLost;
  counters_.lost += check.lost;
  ++counters_.usable;
  synced_ = true;
  last_counter_ = check.frame.counter;
  last_valid_ns_ = {true, rx_ns};
  last_usable_ns_ = {true, rx_ns};
  last_usable_ = check.frame;
  return check;
}

bool FrameChecker::link_ok(MonoTimeNs now_ns) const noexcept {
  return synced_ && last_usable_ns_.has_value && now_ns - last_usable_ns_.ns <= params_.timeout_ns;
}

}  // namespace safetrack::ipc::can
