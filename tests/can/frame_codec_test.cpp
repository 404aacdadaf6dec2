// The CAN frame codec (ipc/can frame_codec.hpp, docs/CAN.md): CRC, layout, saturation of every
// field, counter wrap, and the receiver-side FrameChecker against each IEC 61784-3 error class.
#include "safetrack/ipc/can/frame_codec.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <string_view>

namespace safetrack::ipc::can {
namespace {

constexpr std::uint16_t kDataId = 0x5354;
constexpr std::int64_t kMs = 1'000'000;

std::span<const std::uint8_t> as_bytes(std::string_view s) {
  return {reinterpret_cast<const std::uint8_t*>(s.data()), s.size()};
}

SafetyFrameData sample_data() {
  SafetyFrameData d;
  d.command = SafetyCommandKind::kSlow;
  d.speed_scale = 0.4;
  d.min_distance_m = 1.23;
  d.time_to_collision_s = 2.5;
  d.data_age_ms = 42.0;
  d.fault_bits = fault_bit(SafetyReason::kTrack) | fault_bit(SafetyReason::kSensorStale);
  return d;
}

// Confirms the CRC is CRC-8H2F by its catalogue check value, and differs from SAE J1850's.
TEST(Crc8h2fTest, CheckValueOf123456789) {
  EXPECT_EQ(crc8h2f(as_bytes("123456789")), 0xDF);
  EXPECT_NE(crc8h2f(as_bytes("123456789")), 0x4B);  // CRC-8 SAE J1850 (not used)
  // AUTOSAR SWS CRC Library examples for CRC8H2F.
  const std::array<std::uint8_t, 4> zeros{0x00, 0x00, 0x00, 0x00};
  EXPECT_EQ(crc8h2f(zeros), 0x12);
  const std::array<std::uint8_t, 3> f2{0xF2, 0x01, 0x83};
  EXPECT_EQ(crc8h2f(f2), 0xC2);
}

// Confirms the frame CRC covers the data id then bytes 1..7, exactly as documented.
TEST(FrameCodecTest, FrameCrcCoversDataIdThenPayload) {
  const FrameBytes f = encode_safety(sample_data(), 5, kDataId);
  const std::array<std::uint8_t, 9> covered{0x54, 0x53, f[1], f[2], f[3], f[4], f[5], f[6], f[7]};
  EXPECT_EQ(f[0], crc8h2f(covered));
  EXPECT_EQ(f[0], frame_crc(kDataId, f));
}

// Confirms the documented byte layout of one concrete frame.
TEST(FrameCodecTest, LayoutByteByByte) {
  SafetyFrameData d = sample_data();
  d.fault_bits |= fault_bit(SafetyReason::kInternalFault);
  const FrameBytes f = encode_safety(d, 7, kDataId);
  EXPECT_EQ(f[1], 0x07 | (1 << 4) | 0x40);  // counter 7, command slow, internal fault bit
  EXPECT_EQ(f[2], 100);                     // 0.4 * 250
  EXPECT_EQ(f[3], 123);                     // 123 cm, little endian
  EXPECT_EQ(f[4], 0);
  EXPECT_EQ(f[5], 50);           // 2.5 s / 50 ms
  EXPECT_EQ(f[6], 42);           // ms
  EXPECT_EQ(f[7], 0b0000'0101);  // track (bit 1 -> bit 0), sensor_stale (bit 3 -> bit 2)
}

// Confirms decode(encode(x)) returns x for values on the field grid, and the counter.
TEST(FrameCodecTest, RoundTrip) {
  for (auto kind :
       {SafetyCommandKind::kRun, SafetyCommandKind::kSlow, SafetyCommandKind::kProtectiveStop}) {
    SafetyFrameData d = sample_data();
    d.command = kind;
    if (kind == SafetyCommandKind::kProtectiveStop) d.speed_scale = 0.0;
    d.fault_bits = kCarriedFaultBits;
    for (std::uint8_t counter = 0; counter < 16; ++counter) {
      const FrameBytes f = encode_safety(d, counter, kDataId);
      auto got = decode_safety(f, kDataId);
      ASSERT_TRUE(got.has_value()) << to_string(got.error());
      EXPECT_EQ(got->counter, counter);
      EXPECT_EQ(got->data.command, kind);
      EXPECT_DOUBLE_EQ(got->data.speed_scale, d.speed_scale);
      EXPECT_DOUBLE_EQ(got->data.min_distance_m, 1.23);
      EXPECT_DOUBLE_EQ(got->data.time_to_collision_s, 2.5);
      EXPECT_DOUBLE_EQ(got->data.data_age_ms, 42.0);
      EXPECT_EQ(got->data.fault_bits, kCarriedFaultBits);
    }
  }
  SafetyFrameData none;  // defaults: stop, nothing in range, not approaching, age unknown
  auto got = decode_safety(encode_safety(none, 0, kDataId), kDataId);
  ASSERT_TRUE(got.has_value());
  EXPECT_EQ(got->data, none);
}

// Confirms the counter is taken modulo 16 and wraps from 15 to 0.
TEST(FrameCodecTest, CounterWraps) {
  EXPECT_EQ(decode_safety(encode_safety({}, 15, kDataId), kDataId)->counter, 15);
  EXPECT_EQ(decode_safety(encode_safety({}, 16, kDataId), kDataId)->counter, 0);
  EXPECT_EQ(decode_safety(encode_safety({}, 33, kDataId), kDataId)->counter, 1);
}

// Confirms the speed scale rounds down, saturates at 1 and encodes NaN / negative as 0.
TEST(FrameCodecTest, SpeedScaleSaturatesAndRoundsDown) {
  EXPECT_EQ(encode_speed_scale(0.0), 0);
  EXPECT_EQ(encode_speed_scale(-0.5), 0);
  EXPECT_EQ(encode_speed_scale(std::nan("")), 0);
  EXPECT_EQ(encode_speed_scale(1.0), 250);
  EXPECT_EQ(encode_speed_scale(7.0), 250);
  EXPECT_EQ(encode_speed_scale(kInfinity), 250);
  EXPECT_EQ(encode_speed_scale(0.3), 75);
  EXPECT_EQ(encode_speed_scale(0.0039), 0);    // below one step: rounds down to 0
  EXPECT_EQ(encode_speed_scale(0.9999), 249);  // never rounds up to full speed
}

// Confirms the distance rounds down to cm, saturates at 655.34 m, and +inf means "none".
TEST(FrameCodecTest, DistanceSaturates) {
  EXPECT_EQ(encode_distance_cm(kInfinity), kDistanceNone);
  EXPECT_EQ(encode_distance_cm(655.34), kDistanceMaxCm);
  EXPECT_EQ(encode_distance_cm(1e9), kDistanceMaxCm);
  EXPECT_EQ(encode_distance_cm(655.339), 65533);
  EXPECT_EQ(encode_distance_cm(0.019), 1);
  EXPECT_EQ(encode_distance_cm(-1.0), 0);
  EXPECT_EQ(encode_distance_cm(-kInfinity), 0);
  EXPECT_EQ(encode_distance_cm(std::nan("")), 0);
  SafetyFrameData d;
  d.min_distance_m = 1e6;
  EXPECT_DOUBLE_EQ(decode_safety(encode_safety(d, 0, kDataId), kDataId)->data.min_distance_m,
                   655.34);
}

// Confirms the time to collision rounds down to 50 ms, saturates at 12.7 s, +inf = "none".
TEST(FrameCodecTest, TimeToCollisionSaturates) {
  EXPECT_EQ(encode_ttc(kInfinity), kTtcNone);
  EXPECT_EQ(encode_ttc(12.7), kTtcMaxSteps);
  EXPECT_EQ(encode_ttc(100.0), kTtcMaxSteps);
  EXPECT_EQ(encode_ttc(0.099), 1);
  EXPECT_EQ(encode_ttc(0.1), 2);
  EXPECT_EQ(encode_ttc(-3.0), 0);
  EXPECT_EQ(encode_ttc(std::nan("")), 0);
}

// Confirms the data age rounds up, and anything above 254 ms, NaN or +inf is "unknown / old".
TEST(FrameCodecTest, DataAgeSaturatesToUnknown) {
  EXPECT_EQ(encode_age_ms(0.0), 0);
  EXPECT_EQ(encode_age_ms(-5.0), 0);
  EXPECT_EQ(encode_age_ms(0.2), 1);
  EXPECT_EQ(encode_age_ms(254.0), 254);
  EXPECT_EQ(encode_age_ms(254.01), kAgeUnknown);
  EXPECT_EQ(encode_age_ms(kInfinity), kAgeUnknown);
  EXPECT_EQ(encode_age_ms(std::nan("")), kAgeUnknown);
  EXPECT_EQ(encode_long_age_ms(70000.0), kLongAgeUnknown);
  EXPECT_EQ(encode_long_age_ms(65534.0), 65534);
}

// Confirms only fault bits 1..9 travel, bit 0 (kNone) and higher bits do not.
TEST(FrameCodecTest, FaultBitsCarried) {
  SafetyFrameData d;
  d.fault_bits = 0xFFFFFFFFU;
  EXPECT_EQ(decode_safety(encode_safety(d, 0, kDataId), kDataId)->data.fault_bits,
            kCarriedFaultBits);
  for (unsigned r = 1; r <= 9; ++r) {
    d.fault_bits = fault_bit(static_cast<SafetyReason>(r));
    EXPECT_EQ(decode_safety(encode_safety(d, 0, kDataId), kDataId)->data.fault_bits, d.fault_bits)
        << "reason " << r;
  }
}

// Confirms a protective stop never carries a speed scale above 0, and the decoder rejects one.
TEST(FrameCodecTest, ProtectiveStopForcesSpeedZero) {
  SafetyFrameData d;
  d.command = SafetyCommandKind::kProtectiveStop;
  d.speed_scale = 1.0;
  FrameBytes f = encode_safety(d, 0, kDataId);
  EXPECT_EQ(f[2], 0);
  f[2] = 10;
  f[0] = frame_crc(kDataId, f);
  auto got = decode_safety(f, kDataId);
  ASSERT_FALSE(got.has_value());
  EXPECT_EQ(got.error(), DecodeError::kInconsistent);
}

// Confirms each decode check: length, CRC (every single-bit flip), wrong data id, reserved bit,
// command 3, speed above 250.
TEST(FrameCodecTest, DecodeRejectsMalformedFrames) {
  const FrameBytes good = encode_safety(sample_data(), 3, kDataId);
  EXPECT_EQ(decode_safety(std::span(good).first(7), kDataId).error(), DecodeError::kWrongLength);
  for (std::size_t byte = 0; byte < kFrameBytes; ++byte) {
    for (int bit = 0; bit < 8; ++bit) {
      FrameBytes f = good;
      f[byte] ^= static_cast<std::uint8_t>(1U << bit);
      auto got = decode_safety(f, kDataId);
      ASSERT_FALSE(got.has_value()) << "byte " << byte << " bit " << bit;
      EXPECT_EQ(got.error(), DecodeError::kCrcMismatch);
    }
  }
  EXPECT_EQ(decode_safety(good, kDataId + 1).error(), DecodeError::kCrcMismatch)
      << "masquerade: same payload, other data id";
  const auto with = [&](std::size_t byte, std::uint8_t value) {
    FrameBytes f = good;
    f[byte] = value;
    f[0] = frame_crc(kDataId, f);
    return decode_safety(f, kDataId);
  };
  EXPECT_EQ(with(1, good[1] | 0x80).error(), DecodeError::kReservedBits);
  EXPECT_EQ(with(1, (good[1] & 0xCF) | 0x30).error(), DecodeError::kInvalidCommand);
  EXPECT_EQ(with(2, 251).error(), DecodeError::kInvalidSpeedScale);
  EXPECT_TRUE(with(2, 250).has_value());
}

// Confirms the status frame round trip and its checks.
TEST(FrameCodecTest, StatusFrameRoundTrip) {
  StatusFrameData s;
  s.health = HealthState::kDegraded;
  s.sensors_configured = 0x07;
  s.sensors_ok = 0x05;
  s.command_age_ms = 17.0;
  s.reason = SafetyReason::kSensorStale;
  s.safety_counter = 9;
  const FrameBytes f = encode_status(s, 11, 0x5355);
  auto got = decode_status(f, 0x5355);
  ASSERT_TRUE(got.has_value());
  EXPECT_EQ(got->counter, 11);
  EXPECT_EQ(got->data, s);
  EXPECT_EQ(decode_status(f, 0x5354).error(), DecodeError::kCrcMismatch);
  EXPECT_FALSE(decode_safety(f, 0x5354).has_value()) << "a status frame never passes as safety";
}

// Confirms the unsafe_for_robot_use flag is byte 1 bit 6 of the status frame (docs/CAN.md), round
// trips, and leaves every other field alone; bit 7 stays reserved.
TEST(FrameCodecTest, StatusFrameCarriesUnsafeForRobotUse) {
  StatusFrameData s;
  s.health = HealthState::kOk;
  s.reason = SafetyReason::kTrack;
  const FrameBytes safe = encode_status(s, 3, 0x5355);
  s.unsafe_for_robot_use = true;
  const FrameBytes unsafe = encode_status(s, 3, 0x5355);
  EXPECT_EQ(safe[1] & 0x40, 0);
  EXPECT_EQ(unsafe[1], safe[1] | 0x40);
  for (std::size_t i = 2; i < kFrameBytes; ++i) EXPECT_EQ(unsafe[i], safe[i]) << "byte " << i;
  auto got = decode_status(unsafe, 0x5355);
  ASSERT_TRUE(got.has_value()) << to_string(got.error());
  EXPECT_TRUE(got->data.unsafe_for_robot_use);
  EXPECT_EQ(got->data, s);
  ASSERT_TRUE(decode_status(safe, 0x5355).has_value());
  EXPECT_FALSE(decode_status(safe, 0x5355)->data.unsafe_for_robot_use);
  FrameBytes reserved = unsafe;
  reserved[1] |= 0x80;
  reserved[0] = frame_crc(0x5355, reserved);
  EXPECT_EQ(decode_status(reserved, 0x5355).error(), DecodeError::kReservedBits);
}

// --- FrameChecker: one test per error class --------------------------------------------------

class FrameCheckerTest : public ::testing::Test {
 protected:
  FrameBytes frame(std::uint8_t counter, SafetyCommandKind kind = SafetyCommandKind::kRun) const {
    SafetyFrameData d = sample_data();
    d.command = kind;
    return encode_safety(d, counter, kDataId);
  }
  FrameChecker checker{FrameCheckerParams{kDataId, 60 * kMs, 2}};
};

// Confirms the normal case: the first frame is only a reference, then every frame is usable,
// through the counter wrap, and the link stays ok while frames come in time.
TEST_F(FrameCheckerTest, InSequenceFramesAreUsableAcrossTheWrap) {
  EXPECT_EQ(checker.on_frame(frame(13), 0).status, FrameStatus::kInitial);
  EXPECT_FALSE(checker.link_ok(0));
  std::int64_t t = 0;
  for (std::uint8_t c : {14, 15, 0, 1, 2}) {
    t += 20 * kMs;
    const FrameCheck r = checker.on_frame(frame(c), t);
    EXPECT_EQ(r.status, FrameStatus::kOk) << int(c);
    EXPECT_EQ(r.gap_ns, 20 * kMs);
    EXPECT_TRUE(r.usable());
    EXPECT_TRUE(checker.link_ok(t));
  }
  EXPECT_EQ(checker.counters().usable, 5U);
}

// Corruption: a flipped bit is detected and the frame is not used.
TEST_F(FrameCheckerTest, DetectsCorruption) {
  (void)checker.on_frame(frame(0), 0);
  FrameBytes bad = frame(1);
  bad[3] ^= 0x10;
  const FrameCheck r = checker.on_frame(bad, 20 * kMs);
  EXPECT_EQ(r.status, FrameStatus::kCorrupted);
  EXPECT_EQ(r.decode_error, DecodeError::kCrcMismatch);
  EXPECT_FALSE(r.usable());
  EXPECT_EQ(checker.on_frame(frame(1), 25 * kMs).status, FrameStatus::kOk)
      << "the good copy is still in sequence";
  EXPECT_EQ(checker.counters().corrupted, 1U);
}

// Repetition: the same frame again is discarded and does not keep the link alive.
TEST_F(FrameCheckerTest, DetectsRepetition) {
  (void)checker.on_frame(frame(4), 0);
  EXPECT_EQ(checker.on_frame(frame(5), 20 * kMs).status, FrameStatus::kOk);
  for (int i = 3; i <= 6; ++i) {
    EXPECT_EQ(checker.on_frame(frame(5), i * 10 * kMs).status, FrameStatus::kRepeated);
  }
  EXPECT_FALSE(checker.link_ok(100 * kMs)) << "repeated frames must not refresh the timeout";
  EXPECT_EQ(checker.counters().repeated, 4U);
}

// Wrong sequence: an old frame (counter going back) or a big jump is discarded, and the
// receiver needs one more in-sequence frame before it uses a command again.
TEST_F(FrameCheckerTest, DetectsWrongSequence) {
  (void)checker.on_frame(frame(8), 0);
  EXPECT_EQ(checker.on_frame(frame(9), 20 * kMs).status, FrameStatus::kOk);
  const FrameCheck back = checker.on_frame(frame(7), 40 * kMs);  // delta 14
  EXPECT_EQ(back.status, FrameStatus::kWrongSequence);
  EXPECT_FALSE(checker.link_ok(40 * kMs));
  EXPECT_EQ(checker.on_frame(frame(8), 60 * kMs).status, FrameStatus::kOk);
  EXPECT_TRUE(checker.link_ok(60 * kMs));
  EXPECT_EQ(checker.on_frame(frame(12), 80 * kMs).status, FrameStatus::kWrongSequence)
      << "jump of 4 > max_lost + 1";
  EXPECT_EQ(checker.counters().wrong_sequence, 2U);
}

// Loss: up to max_lost missing frames are tolerated and counted.
TEST_F(FrameCheckerTest, DetectsLoss) {
  (void)checker.on_frame(frame(0), 0);
  const FrameCheck r = checker.on_frame(frame(3), 20 * kMs);  // 1 and 2 lost
  EXPECT_EQ(r.status, FrameStatus::kOkSomeLost);
  EXPECT_EQ(r.lost, 2);
  EXPECT_TRUE(r.usable());
  EXPECT_EQ(checker.counters().lost, 2U);
}

// Delay and timeout: without frames the link times out; a frame arriving after the timeout is
// only a new reference.
TEST_F(FrameCheckerTest, DetectsDelayAndTimeout) {
  (void)checker.on_frame(frame(0), 0);
  (void)checker.on_frame(frame(1), 20 * kMs);
  EXPECT_TRUE(checker.link_ok(80 * kMs));
  EXPECT_FALSE(checker.link_ok(81 * kMs)) << "timeout: 60 ms after the last usable frame";
  const FrameCheck late = checker.on_frame(frame(2), 100 * kMs);
  EXPECT_EQ(late.status, FrameStatus::kDelayed);
  EXPECT_EQ(late.gap_ns, 80 * kMs);
  EXPECT_FALSE(checker.link_ok(100 * kMs));
  EXPECT_EQ(checker.on_frame(frame(3), 120 * kMs).status, FrameStatus::kOk);
  EXPECT_TRUE(checker.link_ok(120 * kMs));
  EXPECT_EQ(checker.counters().delayed, 1U);
}

// Insertion / masquerade: a frame of another source (other data id) fails the CRC.
TEST_F(FrameCheckerTest, DetectsMasquerade) {
  (void)checker.on_frame(frame(0), 0);
  const FrameBytes other = encode_safety(sample_data(), 1, 0x1234);
  EXPECT_EQ(checker.on_frame(other, 20 * kMs).status, FrameStatus::kCorrupted);
}

}  // namespace
}  // namespace safetrack::ipc::can
