// The candump -L log parser (ipc/can candump_log.hpp).
#include "safetrack/ipc/can/candump_log.hpp"

#include <gtest/gtest.h>

#include <limits>

namespace safetrack::ipc::can {
namespace {

// Confirms a standard frame line as candump -L prints it.
TEST(CandumpLogTest, ParsesStandardFrame) {
  auto r = parse_candump_line("(1797158493.854437) vcan0 0A0#DEADBEEF00112233");
  ASSERT_TRUE(r.has_value()) << r.error();
  EXPECT_EQ(r->stamp_ns, 1797158493'854437000LL);
  EXPECT_EQ(r->interface, "vcan0");
  EXPECT_EQ(r->can_id, 0x0A0U);
  EXPECT_FALSE(r->extended);
  EXPECT_FALSE(r->error_frame);
  EXPECT_EQ(r->length, 8);
  EXPECT_EQ(r->data[0], 0xDE);
  EXPECT_EQ(r->data[7], 0x33);
}

// Confirms extended ids, error frames, remote frames, empty data, CAN FD and '.' separators.
TEST(CandumpLogTest, ParsesOtherFrameKinds) {
  auto ext = parse_candump_line("(1.000001) can0 12345678#01");
  ASSERT_TRUE(ext.has_value());
  EXPECT_TRUE(ext->extended);
  EXPECT_EQ(ext->can_id, 0x12345678U);
  EXPECT_EQ(ext->stamp_ns, 1'000'001'000);

  auto err = parse_candump_line("(2.5) can0 20000040#0000000000000000");
  ASSERT_TRUE(err.has_value());
  EXPECT_TRUE(err->error_frame);
  EXPECT_EQ(err->can_id, 0x40U);  // CAN_ERR_BUSOFF
  EXPECT_EQ(err->stamp_ns, 2'500'000'000);

  auto rtr = parse_candump_line("(3.0) can0 123#R");
  ASSERT_TRUE(rtr.has_value());
  EXPECT_TRUE(rtr->remote);
  EXPECT_EQ(rtr->length, 0);

  auto empty = parse_candump_line("(3.0) can0 123#");
  ASSERT_TRUE(empty.has_value());
  EXPECT_EQ(empty->length, 0);

  auto fd = parse_candump_line("(3.0) can0 123##1" + std::string(24, 'A'));
  ASSERT_TRUE(fd.has_value()) << fd.error();
  EXPECT_TRUE(fd->fd);
  EXPECT_EQ(fd->length, 12);

  auto dots = parse_candump_line("  (3.0) can0 123#11.22.33 \r\n");
  ASSERT_TRUE(dots.has_value()) << dots.error();
  EXPECT_EQ(dots->length, 3);
  EXPECT_EQ(dots->data[2], 0x33);
}

// Confirms malformed lines are errors with a message, not crashes.
TEST(CandumpLogTest, RejectsMalformedLines) {
  for (const char* bad :
       {"", "garbage", "(1.0) can0", "(1.0 can0 123#00", "(x.0) can0 123#00", "(1.0) can0 1234#00",
        "(1.0) can0 800#00", "(1.0) can0 123#0", "(1.0) can0 123#GG",
        "(1.0) can0 123#001122334455667788", "(1.0) can0 12G#00"}) {
    auto r = parse_candump_line(bad);
    EXPECT_FALSE(r.has_value()) << "'" << bad << "'";
    if (!r.has_value()) {
      EXPECT_FALSE(r.error().empty());
    }
  }
  EXPECT_TRUE(is_candump_comment(""));
  EXPECT_TRUE(is_candump_comment("   "));
  EXPECT_TRUE(is_candump_comment("# comment"));
  EXPECT_FALSE(is_candump_comment("(1.0) can0 123#00"));
}

// Confirms a timestamp beyond the nanosecond range of int64 (about 9.2e9 s) is refused, not
// wrapped into a negative time (fuzzing found "(9300000000.000000)" printing a negative stamp).
TEST(CandumpLogTest, RejectsTimestampsThatOverflow) {
  for (const char* bad : {"(9300000000.000000) can0 0A0#00", "(999999999999999999.0) can0 0A0#00",
                          "(9223372036.854775808) can0 0A0#00", "(9223372037) can0 0A0#00"}) {
    auto r = parse_candump_line(bad);
    EXPECT_FALSE(r.has_value()) << "'" << bad << "' gave stamp_ns " << r->stamp_ns;
    if (!r.has_value()) {
      EXPECT_NE(r.error().find("timestamp"), std::string::npos) << r.error();
    }
  }
  // The largest representable stamp still parses, exactly.
  auto max = parse_candump_line("(9223372036.854775807) can0 0A0#00");
  ASSERT_TRUE(max.has_value()) << max.error();
  EXPECT_EQ(max->stamp_ns, std::numeric_limits<std::int64_t>::max());
}

// Confirms format_candump_line writes what parse_candump_line reads.
TEST(CandumpLogTest, FormatRoundTrip) {
  CandumpRecord r;
  r.stamp_ns = 1700000000'123456000LL;
  r.interface = "can1";
  r.can_id = 0x0A1;
  r.length = 8;
  for (std::uint8_t i = 0; i < 8; ++i) r.data[i] = static_cast<std::uint8_t>(0x10 * i + i);
  const std::string line = format_candump_line(r);
  EXPECT_EQ(line, "(1700000000.123456) can1 0A1#0011223344556677");
  auto back = parse_candump_line(line);
  ASSERT_TRUE(back.has_value());
  EXPECT_EQ(back->stamp_ns, r.stamp_ns);
  EXPECT_EQ(back->data, r.data);
}

}  // namespace
}  // namespace safetrack::ipc::can
