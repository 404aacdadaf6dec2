// The CoLa codec: request encoding against real request bytes, telegram splitting, answers and
// error answers, CoLa-A tokens. Pure functions: no sockets.
#include <gtest/gtest.h>

#include <array>

#include "safetrack/drivers/sick/cola.hpp"
#include "sick_test_util.hpp"

namespace safetrack::drivers::sick {
namespace {

using sick_test::as_string;
using sick_test::hex_bytes;
using sick_test::text_bytes;

std::vector<std::byte> encoded(Expected<std::size_t, EncodeError> n,
                               std::span<const std::byte> buf) {
  EXPECT_TRUE(n.has_value());
  if (!n) return {};
  return {buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(*n)};
}

// The binary SetAccessMode request equals the bytes recorded from a real LMS111 session.
TEST(ColaEncoder, SetAccessModeMatchesRealBytes) {
  std::array<std::byte, 64> buf{};
  const auto got = encoded(encode_set_access_mode(buf, Encoding::kColaB), buf);
  EXPECT_EQ(got,
            hex_bytes("02020202 00000017 734d4e2053657441636365 73734d6f646520 03 f4724744 b3"));
}

// The binary "sEN LMDscandata 1" request equals the recorded bytes.
TEST(ColaEncoder, SubscribeMatchesRealBytes) {
  std::array<std::byte, 64> buf{};
  const auto got = encoded(encode_scan_subscription(buf, Encoding::kColaB, true), buf);
  EXPECT_EQ(got, hex_bytes("02020202 00000011 73454e204c4d447363616e6461746120 01 33"));
}

// The other start-up requests: binary without a trailing space when they have no parameters,
// ASCII as the documentation spells them.
TEST(ColaEncoder, StartupRequestsBothEncodings) {
  std::array<std::byte, 64> buf{};
  auto b = encoded(encode_start_measurement(buf, Encoding::kColaB), buf);
  ASSERT_EQ(b.size(), 9U + 16U);
  EXPECT_EQ(as_string(std::span(b).subspan(8, 16)), "sMN LMCstartmeas");
  EXPECT_EQ(std::to_integer<int>(b.back()), xor_checksum(std::span(b).subspan(8, 16)));
  b = encoded(encode_run(buf, Encoding::kColaB), buf);
  EXPECT_EQ(as_string(std::span(b).subspan(8, b.size() - 9)), "sMN Run");
  b = encoded(encode_read_output_range(buf, Encoding::kColaB), buf);
  EXPECT_EQ(as_string(std::span(b).subspan(8, b.size() - 9)), "sRN LMPoutputRange");

  EXPECT_EQ(as_string(encoded(encode_set_access_mode(buf, Encoding::kColaA), buf)),
            "\x02sMN SetAccessMode 03 F4724744\x03");
  EXPECT_EQ(as_string(encoded(encode_scan_subscription(buf, Encoding::kColaA, true), buf)),
            "\x02sEN LMDscandata 1\x03");
  EXPECT_EQ(as_string(encoded(encode_scan_subscription(buf, Encoding::kColaA, false), buf)),
            "\x02sEN LMDscandata 0\x03");
  EXPECT_EQ(as_string(encoded(encode_start_measurement(buf, Encoding::kColaA), buf)),
            "\x02sMN LMCstartmeas\x03");
  EXPECT_EQ(as_string(encoded(encode_run(buf, Encoding::kColaA), buf)), "\x02sMN Run\x03");
}

// A buffer too small is an error value, never an overflow.
TEST(ColaEncoder, BufferTooSmallIsAnError) {
  std::array<std::byte, 10> buf{};
  const auto n = encode_set_access_mode(buf, Encoding::kColaB);
  ASSERT_FALSE(n.has_value());
  EXPECT_EQ(n.error(), EncodeError::kBufferTooSmall);
}

// unframe() checks magic, length and checksum of a CoLa-B frame, STX/ETX of a CoLa-A one.
TEST(ColaFraming, UnframeChecksEverything) {
  auto frame = hex_bytes("02020202 00000011 73454e204c4d447363616e6461746120 01 33");
  auto p = unframe(frame, Encoding::kColaB);
  ASSERT_TRUE(p.has_value());
  EXPECT_EQ(p->size(), 17U);
  frame.back() = std::byte{0x34};
  EXPECT_EQ(unframe(frame, Encoding::kColaB).error(), ParseError::kBadChecksum);
  frame[7] = std::byte{0x12};
  EXPECT_EQ(unframe(frame, Encoding::kColaB).error(), ParseError::kBadFraming);
  EXPECT_EQ(unframe(std::span(frame).first(5), Encoding::kColaB).error(), ParseError::kTruncated);
  const auto a = text_bytes("\x02sEA LMDscandata 1\x03");
  ASSERT_TRUE(unframe(a, Encoding::kColaA).has_value());
  EXPECT_EQ(unframe(std::span(a).first(a.size() - 1), Encoding::kColaA).error(),
            ParseError::kBadFraming);
}

// split_telegram() separates type, name and parameters; unknown types are rejected.
TEST(ColaTelegram, SplitsTypeNameParams) {
  const auto p = hex_bytes("73454e204c4d447363616e6461746120 01");
  const auto t = split_telegram(p, Encoding::kColaB);
  ASSERT_TRUE(t.has_value());
  EXPECT_EQ(t->type, CommandType::kSEN);
  EXPECT_EQ(t->name, "LMDscandata");
  ASSERT_EQ(t->params.size(), 1U);
  EXPECT_EQ(std::to_integer<int>(t->params[0]), 1);

  const auto no_params = text_bytes("sMN Run");
  const auto t2 = split_telegram(no_params, Encoding::kColaB);
  ASSERT_TRUE(t2.has_value());
  EXPECT_EQ(t2->name, "Run");
  EXPECT_TRUE(t2->params.empty());

  EXPECT_EQ(split_telegram(text_bytes("xYZ Run"), Encoding::kColaB).error(),
            ParseError::kBadCommandType);
  EXPECT_EQ(split_telegram(text_bytes("sMNRun"), Encoding::kColaB).error(),
            ParseError::kBadFraming);
  EXPECT_EQ(split_telegram(text_bytes("sM"), Encoding::kColaB).error(), ParseError::kTruncated);
}

// Start-up answers decode to their status byte in both encodings; a different answer is
// kUnexpectedCommand rather than a wrong value.
TEST(ColaAnswers, StatusBytes) {
  const auto b = hex_bytes("73414e20536574416363657373 4d6f646520 01");  // sAN SetAccessMode 01
  const auto tb = split_telegram(b, Encoding::kColaB);
  ASSERT_TRUE(tb.has_value());
  EXPECT_EQ(*parse_answer_byte(*tb, CommandType::kSAN, "SetAccessMode"), 1);
  EXPECT_EQ(parse_answer_byte(*tb, CommandType::kSAN, "Run").error(),
            ParseError::kUnexpectedCommand);

  const auto a = text_bytes("sAN LMCstartmeas 0");
  const auto ta = split_telegram(a, Encoding::kColaA);
  ASSERT_TRUE(ta.has_value());
  EXPECT_EQ(*parse_answer_byte(*ta, CommandType::kSAN, "LMCstartmeas"), 0);
  const auto e = text_bytes("sEA LMDscandata 1");
  EXPECT_EQ(
      *parse_answer_byte(*split_telegram(e, Encoding::kColaA), CommandType::kSEA, "LMDscandata"),
      1);
  // Missing value.
  const auto m = text_bytes("sAN Run");
  EXPECT_EQ(
      parse_answer_byte(*split_telegram(m, Encoding::kColaA), CommandType::kSAN, "Run").error(),
      ParseError::kTruncated);
}

// DeviceIdent: name and version, CoLa-A as public drivers quote an LMS1xx's answer
// ("sRA DeviceIdent 10 LMS10x_FieldEval 10 V1.36-21.10.2010", lengths in hex), CoLa-B with u16
// lengths. The request encodes in both encodings.
TEST(ColaAnswers, DeviceIdent) {
  const auto a = text_bytes("sRA DeviceIdent 10 LMS10x_FieldEval 10 V1.36-21.10.2010");
  const auto ta = split_telegram(a, Encoding::kColaA);
  ASSERT_TRUE(ta.has_value());
  const auto ia = parse_device_ident(*ta);
  ASSERT_TRUE(ia.has_value());
  EXPECT_EQ(ia->name, "LMS10x_FieldEval");
  EXPECT_EQ(ia->version, "V1.36-21.10.2010");

  auto b = text_bytes("sRA DeviceIdent ");
  const auto params = hex_bytes("0006 54694d357878 0005 56322e3530");  // "TiM5xx", "V2.50"
  b.insert(b.end(), params.begin(), params.end());
  const auto tb = split_telegram(b, Encoding::kColaB);
  ASSERT_TRUE(tb.has_value());
  const auto ib = parse_device_ident(*tb);
  ASSERT_TRUE(ib.has_value());
  EXPECT_EQ(ib->name, "TiM5xx");
  EXPECT_EQ(ib->version, "V2.50");

  // Truncated (the version is missing) and another answer.
  // erase, not resize: gcc's -Wstringop-overflow (ASan build) cannot see that size() > 7.
  ASSERT_GT(b.size(), 7U);
  b.erase(b.end() - 7, b.end());
  EXPECT_EQ(parse_device_ident(*split_telegram(b, Encoding::kColaB)).error(),
            ParseError::kTruncated);
  const auto other = text_bytes("sRA LMPoutputRange 1");
  EXPECT_EQ(parse_device_ident(*split_telegram(other, Encoding::kColaA)).error(),
            ParseError::kUnexpectedCommand);

  std::array<std::byte, 64> buf{};
  EXPECT_EQ(as_string(encoded(encode_read_device_ident(buf, Encoding::kColaA), buf)),
            "\x02sRN DeviceIdent\x03");
  const auto bin = encoded(encode_read_device_ident(buf, Encoding::kColaB), buf);
  ASSERT_GT(bin.size(), kColaBOverhead);
  EXPECT_EQ(as_string(std::span<const std::byte>(bin).subspan(8, bin.size() - kColaBOverhead)),
            "sRN DeviceIdent");
}

// LMPoutputRange: the documented example 0001 00000d05 fff92230 00225510 is 0.3333 deg from
// -45 to 225 deg (1/10000 deg units), in both encodings.
TEST(ColaAnswers, OutputRangeExample) {
  auto payload = text_bytes("sRA LMPoutputRange ");
  const auto params = hex_bytes("0001 00000d05 fff92230 00225510");
  payload.insert(payload.end(), params.begin(), params.end());
  const auto r = parse_output_range(*split_telegram(payload, Encoding::kColaB));
  ASSERT_TRUE(r.has_value());
  ASSERT_EQ(r->sector_count, 1);
  EXPECT_EQ(r->sectors[0].resolution_1e4deg, 3333U);
  EXPECT_EQ(r->sectors[0].start_1e4deg, -450000);
  EXPECT_EQ(r->sectors[0].stop_1e4deg, 2250000);

  const auto a = text_bytes("sRA LMPoutputRange 1 D05 FFF92230 225510");
  const auto ra = parse_output_range(*split_telegram(a, Encoding::kColaA));
  ASSERT_TRUE(ra.has_value());
  EXPECT_EQ(ra->sectors[0].start_1e4deg, -450000);
  EXPECT_EQ(ra->sectors[0].stop_1e4deg, 2250000);
  // Decimal with a sign is accepted too.
  const auto d = text_bytes("sRA LMPoutputRange 1 +3333 -450000 +2250000");
  EXPECT_EQ(parse_output_range(*split_telegram(d, Encoding::kColaA))->sectors[0].start_1e4deg,
            -450000);
}

// "sFA <code>" maps to a named SOPAS error in both encodings; unknown codes keep their number.
TEST(ColaErrors, ErrorAnswerMapping) {
  const auto b = hex_bytes("734641 0001");  // "sFA" u16 1 (no space, as some devices send it)
  const auto eb = parse_error_answer(*split_telegram(b, Encoding::kColaB));
  ASSERT_TRUE(eb.has_value());
  EXPECT_EQ(eb->error, SopasError::kMethodAccessDenied);
  const auto b2 = hex_bytes("734641 20 0006");  // "sFA " u16 6
  EXPECT_EQ(parse_error_answer(*split_telegram(b2, Encoding::kColaB))->error,
            SopasError::kUnknownError);
  const auto a = text_bytes("sFA 5");
  EXPECT_EQ(parse_error_answer(*split_telegram(a, Encoding::kColaA))->error,
            SopasError::kInvalidData);
  const auto a2 = text_bytes("sFA 1A");
  EXPECT_EQ(parse_error_answer(*split_telegram(a2, Encoding::kColaA))->error,
            SopasError::kComplexArraysNotSupported);
  const auto u = text_bytes("sFA 99");
  const auto eu = parse_error_answer(*split_telegram(u, Encoding::kColaA));
  EXPECT_EQ(eu->error, SopasError::kUnknownCode);
  EXPECT_EQ(eu->code, 0x99U);
  EXPECT_EQ(to_string(SopasError::kMethodAccessDenied), "method access denied (log in first)");
  const auto empty = text_bytes("sFA");
  EXPECT_FALSE(parse_error_answer(*split_telegram(empty, Encoding::kColaB)).has_value());
}

// Encoder and answer parser agree for every parameter type, in both encodings.
TEST(ColaEncoder, WriterRoundTrip) {
  for (const Encoding enc : {Encoding::kColaB, Encoding::kColaA}) {
    std::array<std::byte, 128> buf{};
    TelegramWriter w(buf, enc);
    w.command("sRA LMPoutputRange")
        .u16(2)
        .u32(5000)
        .i32(-50000)
        .i32(1850000)
        .u32(1667)
        .i32(0)
        .i32(-1);
    const auto n = w.finish();
    ASSERT_TRUE(n.has_value());
    const auto payload = unframe(std::span(buf).first(*n), enc);
    ASSERT_TRUE(payload.has_value());
    const auto r = parse_output_range(*split_telegram(*payload, enc));
    ASSERT_TRUE(r.has_value()) << static_cast<int>(enc);
    EXPECT_EQ(r->sector_count, 2);
    EXPECT_EQ(r->sectors[0].start_1e4deg, -50000);
    EXPECT_EQ(r->sectors[0].stop_1e4deg, 1850000);
    EXPECT_EQ(r->sectors[1].resolution_1e4deg, 1667U);
    EXPECT_EQ(r->sectors[1].stop_1e4deg, -1);
  }
}

// A CoLa-A token that is not a number, or too large for its field, is an error value.
TEST(ColaErrors, BadTokens) {
  const auto bad = text_bytes("sAN Run 1G");
  EXPECT_EQ(
      parse_answer_byte(*split_telegram(bad, Encoding::kColaA), CommandType::kSAN, "Run").error(),
      ParseError::kBadToken);
  const auto big = text_bytes("sAN Run 100");
  EXPECT_EQ(
      parse_answer_byte(*split_telegram(big, Encoding::kColaA), CommandType::kSAN, "Run").error(),
      ParseError::kValueOutOfRange);
  const auto neg = text_bytes("sAN Run -1");
  EXPECT_EQ(
      parse_answer_byte(*split_telegram(neg, Encoding::kColaA), CommandType::kSAN, "Run").error(),
      ParseError::kValueOutOfRange);
}

}  // namespace
}  // namespace safetrack::drivers::sick
