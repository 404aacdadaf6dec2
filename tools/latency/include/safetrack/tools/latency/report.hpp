#pragma once
// Output of safetrack-latency: the terminal table, the JSON summary and the SVG histograms.
// Pure (strings in, strings out) apart from write_text_file.
#include <nlohmann/json.hpp>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "safetrack/tools/latency/stats.hpp"

namespace safetrack::tools::latency {

/// One row of a report: a named series of durations [ns].
struct Series {
  std::string name;   ///< e.g. "received->taken"
  std::string label;  ///< e.g. "end to end"
  std::vector<std::int64_t> values_ns;
};

/// A fixed-width table: name, label, n, p50, p99, p99.9, max [ms] (p95 too when `with_p95`).
std::string format_table(std::span<const Series> rows, bool with_p95 = false);

/// {"count", "min_ms", "p50_ms", "p95_ms", "p99_ms", "p99_9_ms", "max_ms", "mean_ms"}.
nlohmann::json summary_json(const Summary& summary);

/// A plain SVG: one log-scale (x: latency) histogram per series, all on the same axis, with the
/// p50 / p99 / max of each marked. `title` goes on top.
std::string render_svg(std::span<const Series> rows, std::string_view title);

/// Writes `text` to `path`. @return an error text, empty on success.
std::string write_text_file(const std::string& path, std::string_view text);

/// "12.345" for ns as ms with three decimals.
std::string format_ms(std::int64_t ns);

}  // namespace safetrack::tools::latency
