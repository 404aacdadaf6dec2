// The pure part of safetrack-latency: nearest-rank percentiles, the stages of a LatencyStamps,
// the log histogram and the report output.
#include <gtest/gtest.h>

#include <numeric>
#include <vector>

#include "safetrack/tools/latency/report.hpp"
#include "safetrack/tools/latency/stats.hpp"

namespace safetrack::tools::latency {
namespace {

std::vector<std::int64_t> one_to(std::int64_t n) {
  std::vector<std::int64_t> v(static_cast<std::size_t>(n));
  std::iota(v.begin(), v.end(), 1);
  return v;
}

TEST(LatencyPercentile, NearestRankOfOneToHundred) {
  const auto v = one_to(100);
  EXPECT_EQ(percentile_sorted(v, 50.0), 50);
  EXPECT_EQ(percentile_sorted(v, 99.0), 99);
  EXPECT_EQ(percentile_sorted(v, 99.9), 100);
  EXPECT_EQ(percentile_sorted(v, 100.0), 100);
  EXPECT_EQ(percentile_sorted(v, 0.0), 1);
  EXPECT_EQ(percentile_sorted(v, 0.5), 1);
  EXPECT_EQ(percentile_sorted(v, 1.5), 2);
}

TEST(LatencyPercentile, P999NeedsAThousandSamples) {
  const auto v = one_to(1000);
  EXPECT_EQ(percentile_sorted(v, 99.9), 999);
  const auto w = one_to(999);
  EXPECT_EQ(percentile_sorted(w, 99.9), 999);  // the maximum below 1000 samples
}

TEST(LatencyPercentile, SingleSample) {
  const std::vector<std::int64_t> v{42};
  for (const double p : {0.0, 50.0, 99.9, 100.0}) EXPECT_EQ(percentile_sorted(v, p), 42);
}

TEST(LatencySummary, UnsortedInputWithOutlier) {
  std::vector<std::int64_t> v{5, 3, 1, 4, 2, 1000};
  const Summary s = summarize(v);
  EXPECT_EQ(s.count, 6U);
  EXPECT_EQ(s.min_ns, 1);
  EXPECT_EQ(s.p50_ns, 3);
  EXPECT_EQ(s.p95_ns, 1000);
  EXPECT_EQ(s.p99_ns, 1000);
  EXPECT_EQ(s.max_ns, 1000);
  EXPECT_DOUBLE_EQ(s.mean_ns, 1015.0 / 6.0);
}

TEST(LatencySummary, EmptyIsAllZero) {
  const Summary s = summarize({});
  EXPECT_EQ(s.count, 0U);
  EXPECT_EQ(s.max_ns, 0);
}

TEST(LatencyStages, EachStageBetweenItsStamps) {
  Stamps s{100, 200, 350, 600, 1000, 1100, 1300, 1700};
  EXPECT_EQ(*stage_duration(s, Stage::kSweepTransport), 100);
  EXPECT_EQ(*stage_duration(s, Stage::kDriver), 150);
  EXPECT_EQ(*stage_duration(s, Stage::kWaitFusion), 250);
  EXPECT_EQ(*stage_duration(s, Stage::kCycle), 400);
  EXPECT_EQ(*stage_duration(s, Stage::kDecide), 100);
  EXPECT_EQ(*stage_duration(s, Stage::kPublish), 200);
  EXPECT_EQ(*stage_duration(s, Stage::kDds), 400);
  EXPECT_EQ(*stage_duration(s, Stage::kEndToEnd), 1500);
  EXPECT_EQ(*stage_duration(s, Stage::kTotal), 1600);
  EXPECT_TRUE(missing_stamps(s).empty());
}

TEST(LatencyStages, ZeroStampsAreSkippedAndReported) {
  Stamps s;  // what the daemon of main sends: only written_ns
  s.written_ns = 1000;
  s.taken_ns = 1250;
  EXPECT_EQ(*stage_duration(s, Stage::kDds), 250);
  for (const Stage st : kStages) {
    if (st != Stage::kDds) {
      EXPECT_FALSE(stage_duration(s, st).has_value()) << stage_name(st);
    }
  }
  const auto missing = missing_stamps(s);
  ASSERT_EQ(missing.size(), 6U);
  EXPECT_EQ(missing.front(), "acquired_ns");
  EXPECT_EQ(missing.back(), "decided_ns");
}

TEST(LatencyStages, NegativeDurationIsKept) {
  // Clocks are one host's monotonic clock; a negative stage is a stamping bug to be seen.
  Stamps s{0, 500, 400, 0, 0, 0, 0, 0};
  EXPECT_EQ(*stage_duration(s, Stage::kDriver), -100);
}

TEST(LatencyHistogram, DecadeBins) {
  const std::vector<std::int64_t> v{0, 500, 1000, 1500, 9999, 10000, 50'000'000, 2'000'000'000};
  const LogHistogram h = log_histogram(v, 3, 9, 1);
  ASSERT_EQ(h.counts.size(), 6U);
  EXPECT_EQ(h.below, 2U);      // 0 and 500 ns
  EXPECT_EQ(h.above, 1U);      // 2 s
  EXPECT_EQ(h.counts[0], 3U);  // [1 us, 10 us)
  EXPECT_EQ(h.counts[1], 1U);  // 10 us
  EXPECT_EQ(h.counts[4], 1U);  // 50 ms
  EXPECT_DOUBLE_EQ(h.bin_lo_ns(0), 1000.0);
  EXPECT_DOUBLE_EQ(h.bin_hi_ns(0), 10000.0);
}

TEST(LatencyHistogram, DecadeRangeCoversData) {
  const std::vector<std::int64_t> v{-5, 0, 30'000, 45'000'000};
  const auto [lo, hi] = decade_range(v);
  EXPECT_EQ(lo, 4);
  EXPECT_EQ(hi, 8);
  EXPECT_EQ(decade_range({}), (std::pair<int, int>{3, 9}));
}

TEST(LatencyReport, TableAndSvgNameEveryStage) {
  std::vector<Series> rows{{"last_byte->taken", "step latency", {1'000'000, 2'000'000, 3'000'000}},
                           {"received->committed", "driver", {}}};
  const std::string table = format_table(rows, true);
  EXPECT_NE(table.find("last_byte->taken"), std::string::npos);
  EXPECT_NE(table.find("2.000"), std::string::npos);  // p50 in ms
  EXPECT_NE(table.find("no data"), std::string::npos);
  const std::string svg = render_svg(rows, "a <title>");
  EXPECT_EQ(svg.rfind("<svg", 0), 0U);
  EXPECT_NE(svg.find("</svg>"), std::string::npos);
  EXPECT_NE(svg.find("a &lt;title&gt;"), std::string::npos);
  EXPECT_NE(svg.find("step latency"), std::string::npos);
  EXPECT_NE(svg.find("<rect x="), std::string::npos);
  const auto j = summary_json(summarize(rows[0].values_ns));
  EXPECT_DOUBLE_EQ(j.at("p50_ms").get<double>(), 2.0);
  EXPECT_DOUBLE_EQ(j.at("max_ms").get<double>(), 3.0);
}

}  // namespace
}  // namespace safetrack::tools::latency
