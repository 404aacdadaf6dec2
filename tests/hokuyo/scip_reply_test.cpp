// Parsers of complete SCIP 2.0 replies (drivers/hokuyo/scip_reply.hpp) and the device-side
// writer (scip_writer.hpp): reference vectors, the real URG-04LX VV reply, every error path.
#include "safetrack/drivers/hokuyo/scip_reply.hpp"

#include <gtest/gtest.h>

#include <array>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "safetrack/drivers/hokuyo/scip_writer.hpp"
#include "scip_test_util.hpp"

namespace safetrack::drivers::hokuyo {
namespace {

using test::bytes;

constexpr std::string_view kGdVector = "GD0540054200\n00P\nm2@0?\n0CB1Dh3j0O\n\n";

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// The computed reply vector of the reference: ranges 1234, 5432, 16000 at time 16000000.
TEST(ScipScanReply, ParsesTheReferenceGdVector) {
  std::array<std::uint32_t, 8> r{};
  const auto s = parse_scan_reply(bytes(kGdVector), r, {});
  ASSERT_TRUE(s) << to_string(s.error());
  EXPECT_TRUE(s->has_data);
  EXPECT_EQ(s->echo.request.command, ScanCommand::kGD);
  EXPECT_EQ(s->echo.request.start_step, 540);
  EXPECT_EQ(s->echo.request.end_step, 542);
  EXPECT_EQ(s->timestamp_ms, 16000000U);
  ASSERT_EQ(s->ranges_mm.size(), 3U);
  EXPECT_EQ(s->ranges_mm[0], 1234U);
  EXPECT_EQ(s->ranges_mm[1], 5432U);
  EXPECT_EQ(s->ranges_mm[2], 16000U);
  EXPECT_TRUE(s->intensities.empty());
}

// The writer produces exactly the reference vector from the same values.
TEST(ScipWriter, WritesTheReferenceGdVector) {
  const std::array<std::uint32_t, 3> ranges{1234, 5432, 16000};
  std::array<char, 128> buf{};
  ReplyWriter w(buf);
  w.echo("GD0540054200").status("00").timestamp(16000000).data(ranges, {}, 3).end();
  ASSERT_TRUE(w.ok());
  EXPECT_EQ(w.view(), kGdVector);
}

// The reference's size check: the full GD reply for steps 0-1080 is 3369 bytes.
TEST(ScipWriter, FullGdReplyHasTheReferenceSize) {
  const auto ranges = test::pattern(1081, 23, 60000);
  const std::string reply = test::scan_reply({ScanCommand::kGD, 0, 1080, 1, 0, 0}, 5, ranges);
  EXPECT_EQ(reply.size(), 3369U);
  EXPECT_EQ(scan_reply_bytes(12, 1081, 3), 3369U);
}

// A writer that runs out of room says so instead of writing past its buffer.
TEST(ScipWriter, ReportsOverflow) {
  std::array<char, 8> buf{};
  ReplyWriter w(buf);
  w.echo("MD0000108001000");
  EXPECT_FALSE(w.ok());
  EXPECT_EQ(w.size(), buf.size());
}

// The real VV reply of a URG-04LX (tests/data/hokuyo): every checksum verifies, fields parse.
TEST(ScipVersionReply, RealUrg04lxVersionReply) {
  const std::string reply = read_file(SAFETRACK_HOKUYO_TEST_DATA "/urg-04lx-vv-reply.bin");
  ASSERT_EQ(reply.size(), 149U);
  const auto v = parse_version_reply(bytes(reply));
  ASSERT_TRUE(v) << to_string(v.error());
  EXPECT_EQ(v->vendor.view(), "Hokuyo Automatic Co.,Ltd.");
  EXPECT_EQ(v->product.view(), "SOKUIKI Sensor URG-04LX-UG01(Simple-URG)");
  EXPECT_EQ(v->firmware.view(), "3.4.03(17/Dec./2012)");
  EXPECT_EQ(v->protocol.view(), "SCIP 2.0");
  EXPECT_EQ(v->serial.view(), "H1510998");
}

// One flipped byte anywhere in a KEY:value line fails its checksum.
TEST(ScipVersionReply, DetectsACorruptedLine) {
  std::string reply = read_file(SAFETRACK_HOKUYO_TEST_DATA "/urg-04lx-vv-reply.bin");
  const std::size_t pos = reply.find("Hokuyo");
  reply[pos] = 'h';
  EXPECT_EQ(parse_version_reply(bytes(reply)).error(), ParseError::kBadChecksum);
}

// UTM-30LX-EW PP values of the reference parse into the geometry the driver uses.
TEST(ScipParametersReply, ParsesUtm30lxEw) {
  const std::string reply = test::pp_reply({});
  const auto p = parse_parameters_reply(bytes(reply));
  ASSERT_TRUE(p) << to_string(p.error());
  EXPECT_EQ(p->model.view(), "UTM-30LX-EW");
  EXPECT_EQ(p->dmin_mm, 23U);
  EXPECT_EQ(p->dmax_mm, 60000U);
  EXPECT_EQ(p->ares, 1440U);
  EXPECT_EQ(p->amin, 0U);
  EXPECT_EQ(p->amax, 1080U);
  EXPECT_EQ(p->afrt, 540U);
  EXPECT_EQ(p->scan_rpm, 2400U);
  EXPECT_DOUBLE_EQ(p->scan_period_s(), 0.025);
}

// A PP reply without a key the geometry needs is refused by name.
TEST(ScipParametersReply, RequiresEveryGeometryKey) {
  std::string reply = test::pp_reply({});
  const std::size_t a = reply.find("AFRT");
  reply.erase(a, reply.find('\n', a) - a + 1);
  EXPECT_EQ(parse_parameters_reply(bytes(reply)).error(), ParseError::kMissingKey);
}

// PP values that contradict each other are refused.
TEST(ScipParametersReply, RejectsInconsistentGeometry) {
  test::PpValues v;
  v.afrt = 2000;  // beyond AMAX
  EXPECT_EQ(parse_parameters_reply(bytes(test::pp_reply(v))).error(),
            ParseError::kInconsistentParams);
  v = {};
  v.ares = 0;
  EXPECT_EQ(parse_parameters_reply(bytes(test::pp_reply(v))).error(),
            ParseError::kInconsistentParams);
  v = {};
  v.dmin = 70000;
  EXPECT_EQ(parse_parameters_reply(bytes(test::pp_reply(v))).error(),
            ParseError::kInconsistentParams);
}

// A PP value that is not a number is refused.
TEST(ScipParametersReply, RejectsNonNumericValues) {
  std::string buf(256, '\0');
  ReplyWriter w(buf);
  w.echo("PP").status("00").key_value("DMIN", "2x3").end();
  buf.resize(w.size());
  EXPECT_EQ(parse_parameters_reply(bytes(buf)).error(), ParseError::kBadNumber);
}

// An error status is not mistaken for parameters.
TEST(ScipParametersReply, ErrorStatusIsReported) {
  EXPECT_EQ(parse_parameters_reply(bytes(test::status_reply("PP", "0E"))).error(),
            ParseError::kErrorStatus);
  EXPECT_EQ(parse_parameters_reply(bytes(test::status_reply("VV", "00"))).error(),
            ParseError::kUnexpectedCommand);
}

// II: laser state and status text.
TEST(ScipStateReply, ParsesLaserAndStatus) {
  std::string buf(512, '\0');
  ReplyWriter w(buf);
  w.echo("II").status("00").key_value("MODL", "UST-10LX").key_value("LASR", "ON");
  w.key_value("SCSP", "2400")
      .key_value("MESM", "Measuring")
      .key_value("STAT", "Sensor works well.");
  w.end();
  buf.resize(w.size());
  const auto s = parse_state_reply(bytes(buf));
  ASSERT_TRUE(s) << to_string(s.error());
  EXPECT_TRUE(s->laser_on);
  EXPECT_EQ(s->model.view(), "UST-10LX");
  EXPECT_EQ(s->status.view(), "Sensor works well.");
}

// TM1 answers with the 4-char device time.
TEST(ScipTimeReply, ParsesDeviceTime) {
  std::string buf(64, '\0');
  ReplyWriter w(buf);
  w.echo("TM1").status("00").timestamp(16000000).end();
  buf.resize(w.size());
  EXPECT_EQ(buf, "TM1\n00P\nm2@0?\n\n");
  EXPECT_EQ(*parse_time_reply(bytes(buf)), 16000000U);
}

// Streamed MD: echo with the remaining count, 99b, time, 1081 values over 51 lines.
TEST(ScipScanReply, RoundTripsAFullMdScan) {
  const ScanRequest r{ScanCommand::kMD, 0, 1080, 1, 0, 0};
  const auto ranges = test::pattern(1081, 0, 65535);
  const std::string reply = test::scan_reply(r, 0xABCDEF, ranges);
  std::vector<std::uint32_t> out(kMaxSteps);
  const auto s = parse_scan_reply(bytes(reply), out, {});
  ASSERT_TRUE(s) << to_string(s.error());
  EXPECT_TRUE(s->has_data);
  EXPECT_EQ(s->status.kind, StatusKind::kDataFollows);
  EXPECT_EQ(s->timestamp_ms, 0xABCDEFU);
  ASSERT_EQ(s->ranges_mm.size(), 1081U);
  for (std::size_t i = 0; i < ranges.size(); ++i) ASSERT_EQ(s->ranges_mm[i], ranges[i]) << i;
}

// ME carries an intensity after each range; both round-trip, also with clustering.
TEST(ScipScanReply, RoundTripsMeWithIntensities) {
  const ScanRequest r{ScanCommand::kME, 0, 1080, 3, 0, 0};
  const auto ranges = test::pattern(361, 23, 60000);
  const auto intens = test::pattern(361, 0, 262143);
  const std::string reply = test::scan_reply(r, 7, ranges, intens);
  std::vector<std::uint32_t> out(kMaxSteps);
  std::vector<std::uint32_t> out_i(kMaxSteps);
  const auto s = parse_scan_reply(bytes(reply), out, out_i);
  ASSERT_TRUE(s) << to_string(s.error());
  ASSERT_EQ(s->ranges_mm.size(), 361U);
  ASSERT_EQ(s->intensities.size(), 361U);
  for (std::size_t i = 0; i < ranges.size(); ++i) {
    ASSERT_EQ(s->ranges_mm[i], ranges[i]) << i;
    ASSERT_EQ(s->intensities[i], intens[i]) << i;
  }
}

// MS: 2-char (12-bit) ranges.
TEST(ScipScanReply, RoundTripsMsTwoCharRanges) {
  const ScanRequest r{ScanCommand::kMS, 44, 725, 1, 0, 0};
  const auto ranges = test::pattern(682, 20, 4095);
  const std::string reply = test::scan_reply(r, 1, ranges);
  std::vector<std::uint32_t> out(kMaxSteps);
  const auto s = parse_scan_reply(bytes(reply), out, {});
  ASSERT_TRUE(s) << to_string(s.error());
  ASSERT_EQ(s->ranges_mm.size(), 682U);
  for (std::size_t i = 0; i < ranges.size(); ++i) ASSERT_EQ(s->ranges_mm[i], ranges[i]) << i;
}

// The answer to MD itself (00, no body) is not a scan.
TEST(ScipScanReply, CommandAnswerHasNoData) {
  std::array<std::uint32_t, 4> out{};
  const auto s = parse_scan_reply(bytes("MD0000108001000\n00P\n\n"), out, {});
  ASSERT_TRUE(s);
  EXPECT_FALSE(s->has_data);
  EXPECT_EQ(s->status.kind, StatusKind::kOk);
  EXPECT_EQ(s->echo.request.end_step, 1080);
}

// An error status on a scan command is reported as status, not as a parse error.
TEST(ScipScanReply, ErrorStatusIsReportedAsStatus) {
  std::array<std::uint32_t, 4> out{};
  const auto s = parse_scan_reply(bytes(test::status_reply("MD0000108001000", "50")), out, {});
  ASSERT_TRUE(s);
  EXPECT_FALSE(s->has_data);
  EXPECT_EQ(s->status.kind, StatusKind::kHardwareFault);
  EXPECT_EQ(s->status.code_view(), "50");
}

// A flipped char in a data line fails that line's checksum.
TEST(ScipScanReply, DetectsBadDataChecksum) {
  std::string reply(kGdVector);
  reply[reply.find("0CB") + 1] = 'D';
  std::array<std::uint32_t, 8> out{};
  EXPECT_EQ(parse_scan_reply(bytes(reply), out, {}).error(), ParseError::kBadChecksum);
}

// Status and time stamp lines carry checksums too.
TEST(ScipScanReply, DetectsBadStatusAndTimeChecksums) {
  std::array<std::uint32_t, 8> out{};
  std::string reply(kGdVector);
  reply[reply.find("00P") + 2] = 'Q';
  EXPECT_EQ(parse_scan_reply(bytes(reply), out, {}).error(), ParseError::kBadChecksum);
  reply = kGdVector;
  reply[reply.find("m2@0?") + 4] = '>';
  EXPECT_EQ(parse_scan_reply(bytes(reply), out, {}).error(), ParseError::kBadChecksum);
}

// Fewer or more values than the echo's step range asked for.
TEST(ScipScanReply, DetectsCountMismatch) {
  std::array<std::uint32_t, 8> out{};
  // Echo asks for 540..543 (4 values), data holds 3.
  std::string reply = "GD0540054300\n00P\nm2@0?\n0CB1Dh3j0O\n\n";
  EXPECT_EQ(parse_scan_reply(bytes(reply), out, {}).error(), ParseError::kCountMismatch);
  reply = "GD0540054100\n00P\nm2@0?\n0CB1Dh3j0O\n\n";  // asks for 2
  EXPECT_EQ(parse_scan_reply(bytes(reply), out, {}).error(), ParseError::kCountMismatch);
}

// More values than the caller's storage: refused before writing anything.
TEST(ScipScanReply, DetectsStorageTooSmall) {
  std::array<std::uint32_t, 2> out{};
  EXPECT_EQ(parse_scan_reply(bytes(kGdVector), out, {}).error(), ParseError::kStorageTooSmall);
  const ScanRequest r{ScanCommand::kME, 0, 1, 1, 0, 0};
  const std::array<std::uint32_t, 2> v{100, 200};
  std::array<std::uint32_t, 2> ok{};
  EXPECT_EQ(parse_scan_reply(bytes(test::scan_reply(r, 0, v, v)), ok, {}).error(),
            ParseError::kStorageTooSmall);
}

// A data line longer than 64 chars + checksum is refused.
TEST(ScipScanReply, DetectsOverlongDataLine) {
  const std::string payload(66, '0');  // 22 values of 3 chars in one line
  const std::string line = payload + checksum(payload);
  const std::string reply = "GD0000002100\n00P\nm2@0?\n" + line + "\n\n";
  std::array<std::uint32_t, 32> out{};
  EXPECT_EQ(parse_scan_reply(bytes(reply), out, {}).error(), ParseError::kLineTooLong);
}

// The framing of any reply: echo, status with checksum, terminating empty line.
TEST(ScipReplyHeader, ChecksFraming) {
  EXPECT_EQ(parse_reply_header(bytes("")).error(), ParseError::kEmpty);
  EXPECT_EQ(parse_reply_header(bytes("\n\n")).error(), ParseError::kEmpty);
  EXPECT_EQ(parse_reply_header(bytes("VV\n00P\n")).error(), ParseError::kTruncated);
  EXPECT_EQ(parse_reply_header(bytes("VV\n")).error(), ParseError::kTruncated);
  EXPECT_EQ(parse_reply_header(bytes("vv\n00P\n\n")).error(), ParseError::kBadEcho);
  EXPECT_EQ(parse_reply_header(bytes("VV\n00\n\n")).error(), ParseError::kBadStatusLine);
  EXPECT_EQ(parse_reply_header(bytes("VV\n00Q\n\n")).error(), ParseError::kBadChecksum);
  const auto h = parse_reply_header(bytes("VV;tag\n00P\nA:b;c\n\n"));
  ASSERT_TRUE(h);
  EXPECT_EQ(h->command, "VV");
  EXPECT_EQ(h->tag, "tag");
  EXPECT_EQ(h->body, "A:b;c\n");
}

// CR LF line ends are tolerated.
TEST(ScipReplyHeader, ToleratesCrLf) {
  std::string reply;
  for (const char c : kGdVector) {
    if (c == '\n') reply += '\r';
    reply += c;
  }
  std::array<std::uint32_t, 8> out{};
  const auto s = parse_scan_reply(bytes(reply), out, {});
  ASSERT_TRUE(s) << to_string(s.error());
  EXPECT_EQ(s->ranges_mm[2], 16000U);
}

// Scan echoes: every command, field widths, tags.
TEST(ScipScanEcho, ParsesFields) {
  const auto e = parse_scan_echo("ME0044072503215;abc");
  ASSERT_TRUE(e);
  EXPECT_EQ(e->request.command, ScanCommand::kME);
  EXPECT_EQ(e->request.start_step, 44);
  EXPECT_EQ(e->request.end_step, 725);
  EXPECT_EQ(e->request.cluster, 3);
  EXPECT_EQ(e->request.skip, 2);
  EXPECT_EQ(e->request.scan_count, 15);
  EXPECT_EQ(parse_scan_echo("VV").error(), ParseError::kUnexpectedCommand);
  EXPECT_EQ(parse_scan_echo("MD000010800100").error(), ParseError::kBadEcho);
  EXPECT_EQ(parse_scan_echo("MD00001080010x0").error(), ParseError::kBadEcho);
  EXPECT_EQ(parse_scan_echo("GD0000108001")->request.command, ScanCommand::kGD);
}

// KEY:value lines: the ';' is required and excluded from the checksum.
TEST(ScipKeyValue, ParsesAndVerifies) {
  const auto kv = parse_key_value_line("PROT:SCIP 2.0;N");
  ASSERT_TRUE(kv);
  EXPECT_EQ(kv->key, "PROT");
  EXPECT_EQ(kv->value, "SCIP 2.0");
  EXPECT_EQ(parse_key_value_line("PROT:SCIP 2.0;O").error(), ParseError::kBadChecksum);
  EXPECT_EQ(parse_key_value_line("PROT:SCIP 2.0N").error(), ParseError::kBadKeyValue);
  EXPECT_EQ(parse_key_value_line(":x;I").error(), ParseError::kBadKeyValue);
}

}  // namespace
}  // namespace safetrack::drivers::hokuyo
