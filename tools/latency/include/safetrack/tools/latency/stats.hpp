#pragma once
// Pure statistics of safetrack-latency: percentiles of a latency series, the pipeline stages of
// one output's LatencyStamps, and a log-scale histogram. No clocks, no I/O (unit-tested in
// tests/latency).
#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string_view>
#include <vector>

namespace safetrack::tools::latency {

/// Summary of one series of durations [ns]. Percentiles are nearest-rank: the smallest sample
/// with at least p % of the samples at or below it (so p99.9 of fewer than 1000 samples is the
/// maximum, and every reported figure is a measured one).
struct Summary {
  std::size_t count{0};
  std::int64_t min_ns{0};
  std::int64_t p50_ns{0};
  std::int64_t p95_ns{0};
  std::int64_t p99_ns{0};
  std::int64_t p999_ns{0};
  std::int64_t max_ns{0};
  double mean_ns{0.0};
};

/// Nearest-rank percentile `p` in [0, 100] of `sorted` (ascending, non-empty).
std::int64_t percentile_sorted(std::span<const std::int64_t> sorted, double p);

/// Summary of `values` (any order); count 0 and all zero when empty.
Summary summarize(std::span<const std::int64_t> values);

/// The stamps of one output (ipc/dds LatencyStampsData), plus the time this subscriber took it.
struct Stamps {
  std::int64_t acquired_ns{0};
  std::int64_t received_ns{0};
  std::int64_t committed_ns{0};
  std::int64_t cycle_start_ns{0};
  std::int64_t cycle_end_ns{0};
  std::int64_t decided_ns{0};
  std::int64_t written_ns{0};
  std::int64_t taken_ns{0};
};

enum class Stage : std::uint8_t {
  kSweepTransport,  ///< acquired -> received: the rest of the sweep and the transport
  kDriver,          ///< received -> committed: parse, convert, push to the ring
  kWaitFusion,      ///< committed -> cycle_start: waiting for the fusion cycle
  kCycle,           ///< cycle_start -> cycle_end: grid, clustering, tracking
  kDecide,          ///< cycle_end -> decided: the safety decision
  kPublish,         ///< decided -> written: building the sample, up to dds_write
  kDds,             ///< written -> taken: DDS delivery to this subscriber
  kEndToEnd,        ///< received -> taken
  kTotal,           ///< acquired -> taken: the whole reaction after the device measured
};
inline constexpr std::size_t kStageCount = 9;
inline constexpr std::array<Stage, kStageCount> kStages{
    Stage::kSweepTransport, Stage::kDriver, Stage::kWaitFusion, Stage::kCycle, Stage::kDecide,
    Stage::kPublish,        Stage::kDds,    Stage::kEndToEnd,   Stage::kTotal};

std::string_view stage_name(Stage stage);   ///< "acquired->received", ...
std::string_view stage_label(Stage stage);  ///< "sweep+transport", ...
/// The stamps a stage runs between.
struct StageBounds {
  std::int64_t Stamps::*from;
  std::int64_t Stamps::*to;
};
StageBounds stage_bounds(Stage stage);

/// The duration of `stage` [ns], or nullopt when either of its stamps is 0 (not filled).
std::optional<std::int64_t> stage_duration(const Stamps& stamps, Stage stage);

/// Names of the stamps that are 0 in `stamps` ("acquired_ns", ...), in pipeline order.
std::vector<std::string_view> missing_stamps(const Stamps& stamps);

/// Log-scale histogram: `bins_per_decade` bins per factor of 10 from 10^lo_exp to 10^hi_exp ns.
struct LogHistogram {
  int lo_exp{3};
  int hi_exp{9};
  int bins_per_decade{10};
  std::vector<std::size_t> counts;        ///< (hi_exp - lo_exp) * bins_per_decade bins
  std::size_t below{0};                   ///< values < 10^lo_exp (including <= 0)
  std::size_t above{0};                   ///< values >= 10^hi_exp
  double bin_lo_ns(std::size_t i) const;  ///< lower edge of bin i [ns]
  double bin_hi_ns(std::size_t i) const;  ///< upper edge of bin i [ns]
};

/// Histogram of `values` over [10^lo_exp, 10^hi_exp) ns. Precondition lo_exp < hi_exp.
LogHistogram log_histogram(std::span<const std::int64_t> values, int lo_exp, int hi_exp,
                           int bins_per_decade);

/// Decade exponents [lo, hi) covering every positive value of `values` (at least one decade;
/// [3, 9) when there is none).
std::pair<int, int> decade_range(std::span<const std::int64_t> values);

}  // namespace safetrack::tools::latency
