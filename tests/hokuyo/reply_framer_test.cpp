// ReplyFramer (drivers/hokuyo/reply_framer.hpp): replies split across reads at every point,
// resynchronisation after garbage, overflow, stray empty lines.
#include "safetrack/drivers/hokuyo/reply_framer.hpp"

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "safetrack/drivers/hokuyo/scip_reply.hpp"
#include "scip_test_util.hpp"

namespace safetrack::drivers::hokuyo {
namespace {

using test::bytes;

std::vector<std::string> drain(ReplyFramer& f) {
  std::vector<std::string> out;
  while (const auto r = f.next()) out.emplace_back(as_text(*r));
  return out;
}

/// Feeds `stream` in pieces cut at `cuts` and collects every reply.
std::vector<std::string> frame(std::string_view stream, const std::vector<std::size_t>& cuts) {
  ReplyFramer f;
  std::vector<std::string> out;
  std::size_t pos = 0;
  std::vector<std::size_t> ends = cuts;
  ends.push_back(stream.size());
  for (const std::size_t end : ends) {
    std::string_view piece = stream.substr(pos, end - pos);
    while (!piece.empty()) {
      const std::size_t n = f.feed(bytes(piece));
      piece.remove_prefix(n);
      for (auto& r : drain(f)) out.push_back(std::move(r));
    }
    pos = end;
  }
  for (auto& r : drain(f)) out.push_back(std::move(r));
  return out;
}

std::string sample_stream() {
  const ScanRequest md{ScanCommand::kMD, 0, 1080, 1, 0, 0};
  const auto ranges = test::pattern(1081, 23, 60000);
  return test::status_reply("QT", "00") + test::pp_reply({}) +
         test::status_reply("MD0000108001000", "00") + test::scan_reply(md, 100, ranges) +
         test::scan_reply(md, 125, ranges);
}

// One read holding several replies yields each of them, byte for byte.
TEST(ReplyFramer, SplitsBackToBackReplies) {
  const std::string stream = sample_stream();
  const auto replies = frame(stream, {});
  ASSERT_EQ(replies.size(), 5U);
  std::string joined;
  for (const auto& r : replies) joined += r;
  EXPECT_EQ(joined, stream);
  EXPECT_EQ(replies[0], "QT\n00P\n\n");
}

// Cut into two reads at every possible point, the same replies come out.
TEST(ReplyFramer, ReassemblesAtEverySplitPoint) {
  const std::string stream = sample_stream();
  const auto whole = frame(stream, {});
  for (std::size_t cut = 1; cut < stream.size(); ++cut) {
    ASSERT_EQ(frame(stream, {cut}), whole) << "cut at " << cut;
  }
}

// Cut at every byte (the worst TCP can do), the same replies come out.
TEST(ReplyFramer, ReassemblesByteByByte) {
  const std::string stream = sample_stream();
  std::vector<std::size_t> cuts;
  for (std::size_t i = 1; i < stream.size(); ++i) cuts.push_back(i);
  EXPECT_EQ(frame(stream, cuts), frame(stream, {}));
}

// Every reply the framer produces from a split scan still parses (the parser sees whole lines).
TEST(ReplyFramer, SplitScanStillParses) {
  const ScanRequest md{ScanCommand::kMD, 0, 1080, 1, 0, 0};
  const std::string scan = test::scan_reply(md, 100, test::pattern(1081, 23, 60000));
  std::vector<std::uint32_t> out(kMaxSteps);
  for (std::size_t cut = 1; cut < scan.size(); cut += 7) {
    const auto replies = frame(scan, {cut, std::min(scan.size() - 1, cut + 1000)});
    ASSERT_EQ(replies.size(), 1U);
    ASSERT_TRUE(parse_scan_reply(bytes(replies[0]), out, {})) << cut;
  }
}

// Garbage before a reply costs only the reply it is glued to: the next one is intact.
TEST(ReplyFramer, ResynchronisesAfterGarbage) {
  const ScanRequest md{ScanCommand::kMD, 0, 1080, 1, 0, 0};
  const auto ranges = test::pattern(1081, 23, 60000);
  const std::string good = test::scan_reply(md, 5, ranges);
  const std::string stream = "\x01\xfe garbage \x7f" + good + good;
  const auto replies = frame(stream, {3, 500});
  ASSERT_EQ(replies.size(), 2U);
  std::vector<std::uint32_t> out(kMaxSteps);
  EXPECT_FALSE(parse_scan_reply(bytes(replies[0]), out, {}));
  EXPECT_TRUE(parse_scan_reply(bytes(replies[1]), out, {}));
}

// Garbage that contains empty lines becomes replies of its own that the parser rejects.
TEST(ReplyFramer, GarbageWithEmptyLinesIsFramedApart) {
  const std::string good = test::status_reply("BM", "00");
  const auto replies = frame("junk\n\nmore junk\n\n" + good, {});
  ASSERT_EQ(replies.size(), 3U);
  EXPECT_FALSE(parse_reply_header(bytes(replies[0])));
  EXPECT_FALSE(parse_reply_header(bytes(replies[1])));
  EXPECT_EQ(replies[2], good);
}

// Stray empty lines between replies are skipped, not returned as replies.
TEST(ReplyFramer, SkipsStrayEmptyLines) {
  const std::string good = test::status_reply("BM", "00");
  const auto replies = frame("\n\n\r\n" + good + "\n\n" + good, {1, 2});
  ASSERT_EQ(replies.size(), 2U);
  EXPECT_EQ(replies[0], good);
  EXPECT_EQ(replies[1], good);
}

// CR LF line ends: the reply ends at an empty line that holds only CR.
TEST(ReplyFramer, ToleratesCrLf) {
  const auto replies = frame("BM\r\n00P\r\n\r\nQT\r\n00P\r\n\r\n", {5});
  ASSERT_EQ(replies.size(), 2U);
  EXPECT_TRUE(parse_reply_header(bytes(replies[0])));
  EXPECT_TRUE(parse_reply_header(bytes(replies[1])));
}

// A "reply" longer than the buffer is dropped up to its empty line; the next one survives.
TEST(ReplyFramer, DropsOverlongReplyAndRecovers) {
  ReplyFramer f;
  const std::string junk(ReplyFramer::kCapacity + 1000, 'x');
  const std::string good = test::status_reply("BM", "00");
  std::string stream = junk + "\nstill junk\n\n" + good;
  std::vector<std::string> out;
  std::string_view rest = stream;
  while (!rest.empty()) {
    rest.remove_prefix(f.feed(bytes(rest)));
    for (auto& r : drain(f)) out.push_back(std::move(r));
  }
  ASSERT_EQ(out.size(), 1U);
  EXPECT_EQ(out[0], good);
  EXPECT_EQ(f.counters().overflows, 1U);
  EXPECT_GT(f.counters().bytes_discarded, ReplyFramer::kCapacity);
}

// A buffer full of complete replies is not an overflow: write_area() waits for next().
TEST(ReplyFramer, FullBufferOfCompleteRepliesIsNotAnOverflow) {
  ReplyFramer f;
  const std::string good = test::status_reply("BM", "00");  // 8 bytes
  std::string stream;
  while (stream.size() < ReplyFramer::kCapacity) stream += good;
  std::size_t fed = f.feed(bytes(stream));
  EXPECT_EQ(fed, ReplyFramer::kCapacity);
  EXPECT_TRUE(f.write_area().empty());
  std::size_t n = 0;
  while (f.next()) ++n;
  EXPECT_EQ(n, ReplyFramer::kCapacity / good.size());
  EXPECT_FALSE(f.write_area().empty());
  EXPECT_EQ(f.counters().overflows, 0U);
}

// reset() forgets a partial reply (after a reconnect).
TEST(ReplyFramer, ResetDropsPartialReply) {
  ReplyFramer f;
  (void)f.feed(bytes("MD0000108001000\n99b\nabc"));
  EXPECT_GT(f.buffered(), 0U);
  f.reset();
  EXPECT_EQ(f.buffered(), 0U);
  (void)f.feed(bytes("BM\n00P\n\n"));
  const auto r = f.next();
  ASSERT_TRUE(r);
  EXPECT_EQ(as_text(*r), "BM\n00P\n\n");
}

}  // namespace
}  // namespace safetrack::drivers::hokuyo
