// The Framer: telegrams reassembled across every split point of a real telegram, resync after
// garbage, bad checksums and oversize lengths counted and skipped, CoLa-A framing.
#include <gtest/gtest.h>

#include <array>
#include <random>

#include "safetrack/drivers/sick/cola.hpp"
#include "safetrack/drivers/sick/scan_data.hpp"
#include "sick_test_util.hpp"

namespace safetrack::drivers::sick {
namespace {

using sick_test::kTimFrameBytes;
using sick_test::text_bytes;

std::vector<std::vector<std::byte>> drain(Framer& f) {
  std::vector<std::vector<std::byte>> out;
  for (auto p = f.next(); !p.empty(); p = f.next()) out.emplace_back(p.begin(), p.end());
  return out;
}

// A real 3374-byte telegram cut at every possible point (as TCP did: 1448 + 1926) comes out
// whole, exactly once, and parses.
TEST(Framer, EverySplitPointOfARealTelegram) {
  const auto cap = sick_test::tim_capture();
  const auto tel = std::span(cap).first(kTimFrameBytes);
  Framer f(Encoding::kColaB);
  for (std::size_t cut = 0; cut <= tel.size(); ++cut) {
    ASSERT_EQ(f.push(tel.first(cut)), cut);
    if (cut < tel.size()) {
      ASSERT_TRUE(f.next().empty()) << cut;
    }
    ASSERT_EQ(f.push(tel.subspan(cut)), tel.size() - cut);
    const auto p = f.next();
    ASSERT_EQ(p.size(), tel.size() - kColaBOverhead) << cut;
    ASSERT_TRUE(parse_scan_data(p, Encoding::kColaB).has_value()) << cut;
    ASSERT_TRUE(f.next().empty());
  }
  EXPECT_EQ(f.counters().telegrams, tel.size() + 1);
  EXPECT_EQ(f.counters().garbage_bytes, 0U);
  EXPECT_EQ(f.counters().bad_checksums, 0U);
}

// The whole capture fed in random chunk sizes yields the 16 telegrams in order.
TEST(Framer, RandomChunksOfTheCapture) {
  const auto cap = sick_test::tim_capture();
  std::mt19937 rng(7);
  for (int round = 0; round < 20; ++round) {
    Framer f(Encoding::kColaB, 8192);
    std::vector<std::uint16_t> counters;
    std::size_t pos = 0;
    while (pos < cap.size()) {
      const std::size_t n =
          std::min<std::size_t>(cap.size() - pos, std::uniform_int_distribution<>(1, 3000)(rng));
      ASSERT_EQ(f.push(std::span(cap).subspan(pos, n)), n);
      pos += n;
      for (auto p = f.next(); !p.empty(); p = f.next()) {
        const auto s = parse_scan_data(p, Encoding::kColaB);
        ASSERT_TRUE(s.has_value());
        counters.push_back(s->header.telegram_counter);
      }
    }
    ASSERT_EQ(counters.size(), 16U);
    for (std::size_t k = 0; k < counters.size(); ++k) EXPECT_EQ(counters[k], 44977 + k);
  }
}

// Garbage before, between and inside (a lone 02 02) the stream is skipped and counted; the
// telegrams around it survive.
TEST(Framer, ResyncAfterGarbage) {
  const auto cap = sick_test::tim_capture();
  const auto t0 = std::span(cap).first(kTimFrameBytes);
  const auto t1 = std::span(cap).subspan(kTimFrameBytes, kTimFrameBytes);
  std::vector<std::byte> stream = text_bytes("hello\x02\x02 junk\x03");
  stream.insert(stream.end(), t0.begin(), t0.end());
  const auto junk = text_bytes("\x02\x02\x02xx");
  stream.insert(stream.end(), junk.begin(), junk.end());
  stream.insert(stream.end(), t1.begin(), t1.end());
  Framer f(Encoding::kColaB);
  ASSERT_EQ(f.push(stream), stream.size());
  const auto got = drain(f);
  ASSERT_EQ(got.size(), 2U);
  EXPECT_EQ(f.counters().garbage_bytes, 13U + 5U);
}

// A telegram with a bad checksum is dropped and counted; the next one is delivered.
TEST(Framer, BadChecksumSkipped) {
  const auto cap = sick_test::tim_capture();
  std::vector<std::byte> stream(cap.begin(), cap.begin() + 3 * kTimFrameBytes);
  stream[2 * kTimFrameBytes - 1] ^= std::byte{0x5A};  // checksum of the second telegram
  Framer f(Encoding::kColaB);
  ASSERT_EQ(f.push(stream), stream.size());
  const auto got = drain(f);
  ASSERT_EQ(got.size(), 2U);
  EXPECT_EQ(f.counters().bad_checksums, 1U);
  EXPECT_EQ(parse_scan_data(got[1], Encoding::kColaB)->header.telegram_counter, 44979);
}

// A corrupted payload byte (checksum now wrong) with the last telegram of the stream also works:
// the frame end coincides with the end of the data.
TEST(Framer, BadChecksumAtEndOfData) {
  const auto cap = sick_test::tim_capture();
  std::vector<std::byte> stream(cap.begin(), cap.begin() + kTimFrameBytes);
  stream[100] ^= std::byte{0x01};
  Framer f(Encoding::kColaB);
  f.push(stream);
  EXPECT_TRUE(drain(f).empty());
  EXPECT_EQ(f.counters().bad_checksums, 1U);
  f.push(std::span(cap).subspan(kTimFrameBytes, kTimFrameBytes));
  EXPECT_EQ(drain(f).size(), 1U);
}

// A length larger than the buffer is oversize: dropped, counted, and the stream resynchronises.
TEST(Framer, OversizeLength) {
  const auto cap = sick_test::tim_capture();
  std::vector<std::byte> stream = sick_test::hex_bytes("02020202 7fffffff 00 01 03");
  stream.insert(stream.end(), cap.begin(), cap.begin() + kTimFrameBytes);
  Framer f(Encoding::kColaB, 4096);
  f.push(stream);
  EXPECT_EQ(drain(f).size(), 1U);
  EXPECT_EQ(f.counters().oversize, 1U);
}

// A small buffer compacts as it goes: many short telegrams pushed in odd-sized pieces through a
// 64-byte framer all come out.
TEST(Framer, SmallBufferCompacts) {
  std::vector<std::byte> stream;
  std::array<std::byte, 64> buf{};
  for (int k = 0; k < 50; ++k) {
    const auto n = encode_scan_subscription(buf, Encoding::kColaB, k % 2 == 0);
    stream.insert(stream.end(), buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(*n));
  }
  Framer f(Encoding::kColaB, 64);
  std::size_t pos = 0, got = 0;
  while (pos < stream.size()) {
    const std::size_t n = std::min<std::size_t>(7, stream.size() - pos);
    const std::size_t pushed = f.push(std::span(stream).subspan(pos, n));
    pos += pushed;
    for (auto p = f.next(); !p.empty(); p = f.next()) ++got;
    ASSERT_GT(pushed + got, 0U);
  }
  EXPECT_EQ(got, 50U);
  EXPECT_EQ(f.counters().garbage_bytes, 0U);
}

// CoLa-A: STX...ETX, split anywhere, garbage and a telegram cut by a new STX are skipped.
TEST(Framer, ColaA) {
  const std::string text = "xx\x02sEA LMDscandata 1\x03\x02sAN Ru\x02sAN Run 1\x03";
  const auto bytes = text_bytes(text);
  for (std::size_t cut = 0; cut <= bytes.size(); ++cut) {
    Framer f(Encoding::kColaA);
    f.push(std::span(bytes).first(cut));
    auto got = drain(f);
    f.push(std::span(bytes).subspan(cut));
    auto more = drain(f);
    got.insert(got.end(), more.begin(), more.end());
    ASSERT_EQ(got.size(), 2U) << cut;
    EXPECT_EQ(sick_test::as_string(got[0]), "sEA LMDscandata 1");
    EXPECT_EQ(sick_test::as_string(got[1]), "sAN Run 1");
    EXPECT_EQ(f.counters().garbage_bytes, 2U + 7U) << cut;
  }
}

// CoLa-A without an ETX within the capacity: oversize, dropped.
TEST(Framer, ColaAOversize) {
  Framer f(Encoding::kColaA, 64);
  std::vector<std::byte> b = text_bytes("\x02");
  b.resize(64, std::byte{'A'});
  f.push(b);
  EXPECT_TRUE(f.next().empty());
  EXPECT_EQ(f.counters().oversize, 1U);
  f.push(text_bytes("\x02sAN Run 1\x03"));
  EXPECT_EQ(sick_test::as_string(f.next()), "sAN Run 1");
}

}  // namespace
}  // namespace safetrack::drivers::sick
