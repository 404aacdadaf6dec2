// Checksums, value encoding, status codes and command encoders of SCIP 2.0
// (drivers/hokuyo/scip.hpp), against the vectors of the protocol reference.
#include "safetrack/drivers/hokuyo/scip.hpp"

#include <gtest/gtest.h>

#include <array>
#include <string>

namespace safetrack::drivers::hokuyo {
namespace {

// The checksum vectors of the reference (checked against real device bytes).
TEST(ScipChecksum, ReferenceVectors) {
  EXPECT_EQ(checksum("00"), 'P');
  EXPECT_EQ(checksum("99"), 'b');
  EXPECT_EQ(checksum("02"), 'R');
  EXPECT_EQ(checksum("PROT:SCIP 2.0"), 'N');
  EXPECT_EQ(checksum("Hokuyo"), 'o');
}

// The checksum is computable at compile time (used for constants).
TEST(ScipChecksum, IsConstexpr) {
  static_assert(checksum("00") == 'P');
  SUCCEED();
}

// The 2/3/4-char decoding vectors of the reference.
TEST(ScipEncoding, DecodesReferenceVectors) {
  EXPECT_EQ(*decode("CB"), 1234U);
  EXPECT_EQ(*decode("1Dh"), 5432U);
  EXPECT_EQ(*decode("m2@0"), 16000000U);
}

// Encoding is the inverse of decoding, for every width.
TEST(ScipEncoding, EncodesReferenceVectorsAndRoundTrips) {
  std::array<char, 4> out{};
  ASSERT_TRUE(encode(1234, std::span<char>(out.data(), 2)));
  EXPECT_EQ(std::string(out.data(), 2), "CB");
  ASSERT_TRUE(encode(5432, std::span<char>(out.data(), 3)));
  EXPECT_EQ(std::string(out.data(), 3), "1Dh");
  ASSERT_TRUE(encode(16000000, out));
  EXPECT_EQ(std::string(out.data(), 4), "m2@0");
  for (const std::uint32_t v : {0U, 1U, 63U, 64U, 4095U, 262143U, 16777215U}) {
    ASSERT_TRUE(encode(v, out));
    EXPECT_EQ(*decode({out.data(), 4}), v);
  }
}

// Values that do not fit, and bad widths, are refused instead of silently cut.
TEST(ScipEncoding, RefusesValuesThatDoNotFit) {
  std::array<char, 4> out{};
  EXPECT_FALSE(encode(4096, std::span<char>(out.data(), 2)));
  EXPECT_FALSE(encode(1U << 24U, out));
  EXPECT_FALSE(encode(1, std::span<char>(out.data(), 0)));
}

// A char outside 0x30..0x6F, an empty or a too long field is an encoding error.
TEST(ScipEncoding, RejectsCharsOutsideTheAlphabet) {
  EXPECT_EQ(decode("C/").error(), ParseError::kBadEncoding);  // 0x2F
  EXPECT_EQ(decode("Cp").error(), ParseError::kBadEncoding);  // 0x70
  EXPECT_EQ(decode("").error(), ParseError::kBadEncoding);
  EXPECT_EQ(decode("00000").error(), ParseError::kBadEncoding);
  EXPECT_EQ(*decode("o"), 63U);
  EXPECT_EQ(*decode("0"), 0U);
}

// Status codes map to named kinds; BM has its own meaning of 01 and 02.
TEST(ScipStatus, MapsCodesToNamedKinds) {
  const auto k = [](std::string_view cmd, const char* code) {
    return classify_status(cmd, {code[0], code[1]});
  };
  EXPECT_EQ(k("MD", "00"), StatusKind::kOk);
  EXPECT_EQ(k("MD", "99"), StatusKind::kDataFollows);
  for (const char* c : {"01", "02", "03", "04", "05", "06", "07"}) {
    EXPECT_EQ(k("MD", c), StatusKind::kParameterError) << c;
  }
  EXPECT_EQ(k("XX", "0E"), StatusKind::kUnknownCommand);
  EXPECT_EQ(k("MD", "10"), StatusKind::kLaserOff);
  EXPECT_EQ(k("MD", "21"), StatusKind::kStopped);
  EXPECT_EQ(k("MD", "49"), StatusKind::kStopped);
  EXPECT_EQ(k("MD", "50"), StatusKind::kHardwareFault);
  EXPECT_EQ(k("MD", "97"), StatusKind::kHardwareFault);
  EXPECT_EQ(k("MD", "98"), StatusKind::kResumed);
  EXPECT_EQ(k("MD", "08"), StatusKind::kUnrecognised);
  EXPECT_EQ(k("MD", "?!"), StatusKind::kUnrecognised);
  // BM: 01 = laser malfunction, 02 = already on (success).
  EXPECT_EQ(k("BM", "01"), StatusKind::kHardwareFault);
  EXPECT_EQ(k("BM", "02"), StatusKind::kOk);
  EXPECT_EQ(k("BM", "00"), StatusKind::kOk);
}

// Which statuses count as success.
TEST(ScipStatus, OkCoversDataAndResumed) {
  DeviceStatus s;
  s.kind = StatusKind::kDataFollows;
  EXPECT_TRUE(s.ok());
  s.kind = StatusKind::kResumed;
  EXPECT_TRUE(s.ok());
  s.kind = StatusKind::kHardwareFault;
  EXPECT_FALSE(s.ok());
}

// Every parameterless command encodes to its text and LF.
TEST(ScipCommands, EncodesSimpleCommands) {
  const std::pair<SimpleCommand, const char*> cases[] = {
      {SimpleCommand::kVersion, "VV\n"},         {SimpleCommand::kParameters, "PP\n"},
      {SimpleCommand::kState, "II\n"},           {SimpleCommand::kLaserOn, "BM\n"},
      {SimpleCommand::kLaserOff, "QT\n"},        {SimpleCommand::kReset, "RS\n"},
      {SimpleCommand::kPartialReset, "RT\n"},    {SimpleCommand::kTimeAdjustEnter, "TM0\n"},
      {SimpleCommand::kTimeAdjustRead, "TM1\n"}, {SimpleCommand::kTimeAdjustLeave, "TM2\n"},
  };
  for (const auto& [c, text] : cases) EXPECT_EQ(encode_command(c)->view(), text);
  EXPECT_EQ(encode_command(SimpleCommand::kVersion, "abc")->view(), "VV;abc\n");
}

// MD/ME/MS carry ssssEEEEccsnn, GD/GE/GS only ssssEEEEcc (the reference's GD vector).
TEST(ScipCommands, EncodesScanRequests) {
  ScanRequest md{ScanCommand::kMD, 0, 1080, 1, 0, 0};
  EXPECT_EQ(encode_command(md)->view(), "MD0000108001000\n");
  ScanRequest me{ScanCommand::kME, 44, 725, 3, 2, 15};
  EXPECT_EQ(encode_command(me)->view(), "ME0044072503215\n");
  ScanRequest gd{ScanCommand::kGD, 540, 542, 0, 0, 0};
  EXPECT_EQ(encode_command(gd)->view(), "GD0540054200\n");
  ScanRequest ms{ScanCommand::kMS, 0, 1080, 1, 9, 99};
  EXPECT_EQ(encode_command(ms, "t1")->view(), "MS0000108001999;t1\n");
}

// Parameters outside their fields are refused by name.
TEST(ScipCommands, RefusesOutOfRangeParameters) {
  EXPECT_EQ(encode_command(ScanRequest{ScanCommand::kMD, 10, 5, 1, 0, 0}).error(),
            CommandError::kStepOutOfRange);
  EXPECT_EQ(encode_command(ScanRequest{ScanCommand::kMD, 0, 10000, 1, 0, 0}).error(),
            CommandError::kStepOutOfRange);
  EXPECT_EQ(encode_command(ScanRequest{ScanCommand::kMD, 0, 10, 100, 0, 0}).error(),
            CommandError::kClusterTooLarge);
  EXPECT_EQ(encode_command(ScanRequest{ScanCommand::kMD, 0, 10, 1, 10, 0}).error(),
            CommandError::kSkipTooLarge);
  EXPECT_EQ(encode_command(ScanRequest{ScanCommand::kMD, 0, 10, 1, 0, 100}).error(),
            CommandError::kCountTooLarge);
  EXPECT_EQ(encode_command(SimpleCommand::kVersion, "a;b").error(), CommandError::kBadTag);
  EXPECT_EQ(encode_command(SimpleCommand::kVersion, "12345678901234567").error(),
            CommandError::kBadTag);
  EXPECT_EQ(encode_command(SimpleCommand::kVersion, "a b").error(), CommandError::kBadTag);
}

// The number of values of a request, with and without clustering.
TEST(ScipCommands, ValueCount) {
  EXPECT_EQ(value_count(0, 1080, 1), 1081U);
  EXPECT_EQ(value_count(0, 1080, 0), 1081U);
  EXPECT_EQ(value_count(0, 1080, 3), 361U);
  EXPECT_EQ(value_count(540, 542, 0), 3U);
  EXPECT_EQ(value_count(5, 4, 1), 0U);
}

// Every error has a readable name.
TEST(ScipErrors, HaveNames) {
  for (int i = 0; i <= static_cast<int>(ParseError::kErrorStatus); ++i) {
    EXPECT_NE(to_string(static_cast<ParseError>(i)), "?") << i;
  }
  for (int i = 0; i <= static_cast<int>(StatusKind::kUnrecognised); ++i) {
    EXPECT_NE(to_string(static_cast<StatusKind>(i)), "?") << i;
  }
}

}  // namespace
}  // namespace safetrack::drivers::hokuyo
