#include "safetrack/tools/latency/stats.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace safetrack::tools::latency {

std::int64_t percentile_sorted(std::span<const std::int64_t> sorted, double p) {
  const std::size_t n = sorted.size();
  // The epsilon keeps 99.9 % of 1000 at rank 999 (0.999 * 1000 is 999.0000000000001).
  const double rank = std::ceil(std::clamp(p, 0.0, 100.0) / 100.0 * static_cast<double>(n) - 1e-9);
  const std::size_t index = rank < 1.0 ? 0 : static_cast<std::size_t>(rank) - 1;
  return sorted[std::min(index, n - 1)];
}

Summary summarize(std::span<const std::int64_t> values) {
  Summary s;
  if (values.empty()) return s;
  std::vector<std::int64_t> v(values.begin(), values.end());
  std::sort(v.begin(), v.end());
  s.count = v.size();
  s.min_ns = v.front();
  s.max_ns = v.back();
  s.p50_ns = percentile_sorted(v, 50.0);
  s.p95_ns = percentile_sorted(v, 95.0);
  s.p99_ns = percentile_sorted(v, 99.0);
  s.p999_ns = percentile_sorted(v, 99.9);
  long double sum = 0.0L;
  for (const auto x : v) sum += static_cast<long double>(x);
  s.mean_ns = static_cast<double>(sum / static_cast<long double>(v.size()));
  return s;
}

std::string_view stage_name(Stage stage) {
  switch (stage) {
    case Stage::kSweepTransport:
      return "acquired->received";
    case Stage::kDriver:
      return "received->committed";
    case Stage::kWaitFusion:
      return "committed->cycle_start";
    case Stage::kCycle:
      return "cycle_start->cycle_end";
    case Stage::kDecide:
      return "cycle_end->decided";
    case Stage::kPublish:
      return "decided->written";
    case Stage::kDds:
      return "written->taken";
    case Stage::kEndToEnd:
      return "received->taken";
    case Stage::kTotal:
      return "acquired->taken";
  }
  return "?";
}

std::string_view stage_label(Stage stage) {
  switch (stage) {
    case Stage::kSweepTransport:
      return "sweep+transport";
    case Stage::kDriver:
      return "driver";
    case Stage::kWaitFusion:
      return "wait for fusion";
    case Stage::kCycle:
      return "fusion+tracking";
    case Stage::kDecide:
      return "decision";
    case Stage::kPublish:
      return "publish";
    case Stage::kDds:
      return "DDS";
    case Stage::kEndToEnd:
      return "end to end";
    case Stage::kTotal:
      return "total reaction";
  }
  return "?";
}

StageBounds stage_bounds(Stage stage) {
  switch (stage) {
    case Stage::kSweepTransport:
      return {&Stamps::acquired_ns, &Stamps::received_ns};
    case Stage::kDriver:
      return {&Stamps::received_ns, &Stamps::committed_ns};
    case Stage::kWaitFusion:
      return {&Stamps::committed_ns, &Stamps::cycle_start_ns};
    case Stage::kCycle:
      return {&Stamps::cycle_start_ns, &Stamps::cycle_end_ns};
    case Stage::kDecide:
      return {&Stamps::cycle_end_ns, &Stamps::decided_ns};
    case Stage::kPublish:
      return {&Stamps::decided_ns, &Stamps::written_ns};
    case Stage::kDds:
      return {&Stamps::written_ns, &Stamps::taken_ns};
    case Stage::kEndToEnd:
      return {&Stamps::received_ns, &Stamps::taken_ns};
    case Stage::kTotal:
      return {&Stamps::acquired_ns, &Stamps::taken_ns};
  }
  return {&Stamps::taken_ns, &Stamps::taken_ns};
}

std::optional<std::int64_t> stage_duration(const Stamps& stamps, Stage stage) {
  const StageBounds b = stage_bounds(stage);
  const std::int64_t from = stamps.*b.from;
  const std::int64_t to = stamps.*b.to;
  if (from == 0 || to == 0) return std::nullopt;
  return to - from;
}

std::vector<std::string_view> missing_stamps(const Stamps& stamps) {
  std::vector<std::string_view> out;
  const std::pair<std::int64_t, std::string_view> all[] = {
      {stamps.acquired_ns, "acquired_ns"},   {stamps.received_ns, "received_ns"},
      {stamps.committed_ns, "committed_ns"}, {stamps.cycle_start_ns, "cycle_start_ns"},
      {stamps.cycle_end_ns, "cycle_end_ns"}, {stamps.decided_ns, "decided_ns"},
      {stamps.written_ns, "written_ns"},     {stamps.taken_ns, "taken_ns"}};
  for (const auto& [value, name] : all) {
    if (value == 0) out.push_back(name);
  }
  return out;
}

double LogHistogram::bin_lo_ns(std::size_t i) const {
  return std::pow(10.0, lo_exp + static_cast<double>(i) / bins_per_decade);
}

double LogHistogram::bin_hi_ns(std::size_t i) const {
  return std::pow(10.0, lo_exp + static_cast<double>(i + 1) / bins_per_decade);
}

LogHistogram log_histogram(std::span<const std::int64_t> values, int lo_exp, int hi_exp,
                           int bins_per_decade) {
  LogHistogram h;
  h.lo_exp = lo_exp;
  h.hi_exp = hi_exp;
  h.bins_per_decade = std::max(1, bins_per_decade);
  const std::size_t bins = static_cast<std::size_t>(std::max(1, hi_exp - lo_exp)) *
                           static_cast<std::size_t>(h.bins_per_decade);
  h.counts.assign(bins, 0);
  for (const auto v : values) {
    if (v <= 0) {
      ++h.below;
      continue;
    }
    const double pos = (std::log10(static_cast<double>(v)) - lo_exp) * h.bins_per_decade;
    if (pos < 0.0) {
      ++h.below;
    } else if (pos >= static_cast<double>(bins)) {
      ++h.above;
    } else {
      ++h.counts[static_cast<std::size_t>(pos)];
    }
  }
  return h;
}

std::pair<int, int> decade_range(std::span<const std::int64_t> values) {
  std::int64_t lo = 0, hi = 0;
  for (const auto v : values) {
    if (v <= 0) continue;
    lo = lo == 0 ? v : std::min(lo, v);
    hi = std::max(hi, v);
  }
  if (hi == 0) return {3, 9};
  const int lo_exp = static_cast<int>(std::floor(std::log10(static_cast<double>(lo))));
  int hi_exp = static_cast<int>(std::floor(std::log10(static_cast<double>(hi)))) + 1;
  if (hi_exp <= lo_exp) hi_exp = lo_exp + 1;
  return {lo_exp, hi_exp};
}

}  // namespace safetrack::tools::latency
