// Fuzz target of the CAN frame codec (ipc/can frame_codec): decode_safety, decode_status and the
// receiver's FrameChecker on arbitrary frames, and encode_safety / encode_status on arbitrary
// values (every double bit pattern: NaN, infinities, negatives, huge).
//
// Properties:
//  - round trip: every frame decode_* accepts is re-encoded by encode_* to exactly the same
//    8 bytes (the decoder accepts nothing the encoder would not produce);
//  - encode then decode never fails, keeps command, health, counters and carried fault bits, and
//    rounds every value towards the safe side (scale, distance, time to collision down or equal;
//    data age up or equal; NaN as the most restrictive value);
//  - the FrameChecker's counters add up and the link is never ok without a usable frame.
//
// Input: bytes 0..1 = data id (low byte first), then records. Record byte 0 = kind:
//   bit 0 = 0: a frame (8 bytes follow; bit 1: status frame; bit 2: fix byte 0 to the CRC so the
//          field checks are reached; bits 3..7: receive-time step in ms for the checker);
//   bit 0 = 1: values to encode (bit 1: status), 8 bytes per double, as the record needs.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>

#include "fuzz_check.hpp"
#include "fuzz_reader.hpp"
#include "safetrack/ipc/can/frame_codec.hpp"

namespace {

namespace can = safetrack::ipc::can;

using safetrack::fuzz::Reader;

can::FrameBytes read_frame(Reader& in) {
  can::FrameBytes f{};
  for (auto& b : f) b = in.byte();
  return f;
}

void check_round_trip_safety(const can::FrameBytes& f, std::uint16_t data_id) {
  const auto d = can::decode_safety(f, data_id);
  if (!d) return;
  SAFETRACK_FUZZ_CHECK(d->counter < can::kCounterModulo);
  SAFETRACK_FUZZ_CHECK((d->data.fault_bits & ~can::kCarriedFaultBits) == 0);
  SAFETRACK_FUZZ_CHECK(d->data.speed_scale >= 0.0 && d->data.speed_scale <= 1.0);
  SAFETRACK_FUZZ_CHECK(d->data.command != can::SafetyCommandKind::kProtectiveStop ||
                       d->data.speed_scale == 0.0);
  SAFETRACK_FUZZ_CHECK(can::encode_safety(d->data, d->counter, data_id) == f);
}

void check_round_trip_status(const can::FrameBytes& f, std::uint16_t data_id) {
  const auto d = can::decode_status(f, data_id);
  if (!d) return;
  SAFETRACK_FUZZ_CHECK(d->counter < can::kCounterModulo);
  SAFETRACK_FUZZ_CHECK(d->data.safety_counter < can::kCounterModulo);
  SAFETRACK_FUZZ_CHECK(can::encode_status(d->data, d->counter, data_id) == f);
}

// The encoder's rounding slack (1e-9 of a step, frame_codec.cpp) lets a value a hair below a step
// encode as that step: far below every field's resolution, and allowed here.
constexpr double kSlack = 1e-9;

// `decoded` is no less restrictive than `sent`.
bool at_most(double decoded, double sent) {
  return std::isnan(sent) ? decoded == 0.0 : decoded <= std::max(sent, 0.0) + kSlack;
}

void check_encode_safety(Reader& in, std::uint16_t data_id) {
  can::SafetyFrameData v;
  const std::uint8_t cmd = in.byte();
  v.command = static_cast<can::SafetyCommandKind>(cmd % 4);  // 3: out of range
  const std::uint8_t counter = in.byte();
  v.fault_bits = static_cast<std::uint32_t>(in.byte()) |
                 static_cast<std::uint32_t>(in.byte()) << 8 |
                 static_cast<std::uint32_t>(in.byte()) << 16;
  v.speed_scale = in.real();
  v.min_distance_m = in.real();
  v.time_to_collision_s = in.real();
  v.data_age_ms = in.real();
  const can::FrameBytes f = can::encode_safety(v, counter, data_id);
  const auto d = can::decode_safety(f, data_id);
  SAFETRACK_FUZZ_CHECK(d.has_value());
  const can::SafetyFrameData& out = d->data;
  const auto sent_cmd = std::min<unsigned>(cmd % 4, 2);
  SAFETRACK_FUZZ_CHECK(static_cast<unsigned>(out.command) == sent_cmd);
  SAFETRACK_FUZZ_CHECK(d->counter == counter % can::kCounterModulo);
  // Reasons 1..8 keep their bit; every reason from 9 on shows as internal_fault (bit 9).
  const std::uint32_t expected_bits =
      (v.fault_bits & 0x1FEU) | ((v.fault_bits >> 9) != 0 ? 0x200U : 0U);
  SAFETRACK_FUZZ_CHECK(out.fault_bits == expected_bits);
  SAFETRACK_FUZZ_CHECK(at_most(out.speed_scale, std::min(v.speed_scale, 1.0)));
  if (sent_cmd == 2) SAFETRACK_FUZZ_CHECK(out.speed_scale == 0.0);
  SAFETRACK_FUZZ_CHECK(at_most(out.min_distance_m, v.min_distance_m));
  SAFETRACK_FUZZ_CHECK(at_most(out.time_to_collision_s, v.time_to_collision_s));
  // Age: unknown (NaN) and anything beyond the field's range decode as +inf (unknown).
  SAFETRACK_FUZZ_CHECK(std::isnan(v.data_age_ms) ? std::isinf(out.data_age_ms)
                                                 : out.data_age_ms >= v.data_age_ms - kSlack);
  check_round_trip_safety(f, data_id);
}

void check_encode_status(Reader& in, std::uint16_t data_id) {
  can::StatusFrameData v;
  const std::uint8_t health = in.byte();
  v.health = static_cast<can::HealthState>(health % 4);
  v.sensors_configured = in.byte();
  v.sensors_ok = in.byte();
  v.reason = static_cast<can::SafetyReason>(in.byte());
  v.safety_counter = in.byte();
  const std::uint8_t counter = in.byte();
  v.command_age_ms = in.real();
  const can::FrameBytes f = can::encode_status(v, counter, data_id);
  const auto d = can::decode_status(f, data_id);
  SAFETRACK_FUZZ_CHECK(d.has_value());
  SAFETRACK_FUZZ_CHECK(static_cast<unsigned>(d->data.health) == std::min<unsigned>(health % 4, 2));
  SAFETRACK_FUZZ_CHECK(d->data.sensors_configured == v.sensors_configured);
  SAFETRACK_FUZZ_CHECK(d->data.sensors_ok == v.sensors_ok);
  SAFETRACK_FUZZ_CHECK(d->data.reason == v.reason);
  SAFETRACK_FUZZ_CHECK(d->data.safety_counter == v.safety_counter % can::kCounterModulo);
  SAFETRACK_FUZZ_CHECK(d->counter == counter % can::kCounterModulo);
  SAFETRACK_FUZZ_CHECK(std::isnan(v.command_age_ms)
                           ? std::isinf(d->data.command_age_ms)
                           : d->data.command_age_ms >= v.command_age_ms - kSlack);
  check_round_trip_status(f, data_id);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  Reader in(data, size);
  const auto data_id = static_cast<std::uint16_t>(in.byte() | (in.byte() << 8));
  can::FrameChecker checker(can::FrameCheckerParams{data_id, 60'000'000, 2});
  safetrack::MonoTimeNs rx_ns = 1'000'000'000;
  int guard = 0;
  while (!in.done() && ++guard < 10000) {
    const std::uint8_t kind = in.byte();
    const bool status = (kind & 2U) != 0;
    if ((kind & 1U) != 0) {
      status ? check_encode_status(in, data_id) : check_encode_safety(in, data_id);
      continue;
    }
    can::FrameBytes f = read_frame(in);
    if ((kind & 4U) != 0) f[0] = can::frame_crc(data_id, f);
    if (status) {
      check_round_trip_status(f, data_id);
      continue;
    }
    check_round_trip_safety(f, data_id);
    rx_ns += static_cast<safetrack::MonoTimeNs>(kind >> 3) * 5'000'000;
    const can::FrameCheck check = checker.on_frame(f, rx_ns);
    SAFETRACK_FUZZ_CHECK(check.usable() == (check.status == can::FrameStatus::kOk ||
                                            check.status == can::FrameStatus::kOkSomeLost));
    SAFETRACK_FUZZ_CHECK(!check.usable() || checker.link_ok(rx_ns));
    SAFETRACK_FUZZ_CHECK(!checker.link_ok(rx_ns) || checker.has_usable());
    SAFETRACK_FUZZ_CHECK(!checker.link_ok(rx_ns + 60'000'001));
  }
  const can::FrameCheckerCounters& c = checker.counters();
  SAFETRACK_FUZZ_CHECK(c.usable + c.corrupted + c.repeated + c.wrong_sequence + c.delayed <=
                       c.frames);
  return 0;
}
