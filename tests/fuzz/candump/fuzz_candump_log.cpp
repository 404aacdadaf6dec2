// Fuzz target of the candump -L log path of safetrack-can-decode: every line of the input
// through the tool's Analyzer::on_log_line (parse_candump_line, frame checker, counters, gaps),
// as `safetrack-can-decode --log` reads a log. Nothing may crash or hit undefined behaviour (the
// time field once overflowed: "(9300000000.000000)" became a negative stamp).
//
// Invariants: a parsed record has a non-negative stamp, a length within its frame kind, an id
// within its width; format_candump_line of it parses back to the same record (stamp to the
// microsecond the format keeps); the Analyzer's counts add up.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "analyzer.hpp"
#include "fuzz_check.hpp"
#include "safetrack/ipc/can/candump_log.hpp"

namespace {

namespace can = safetrack::ipc::can;
namespace tool = safetrack::tools::can_decode;

void check_record(const can::CandumpRecord& r) {
  SAFETRACK_FUZZ_CHECK(r.stamp_ns >= 0);
  SAFETRACK_FUZZ_CHECK(r.length <= (r.fd ? 64U : 8U));
  SAFETRACK_FUZZ_CHECK(r.can_id <= (r.extended ? 0x1FFFFFFFU : 0x7FFU));
  const auto back = can::parse_candump_line(can::format_candump_line(r));
  SAFETRACK_FUZZ_CHECK(back.has_value());
  SAFETRACK_FUZZ_CHECK(back->stamp_ns == r.stamp_ns / 1000 * 1000);
  SAFETRACK_FUZZ_CHECK(back->interface == r.interface);
  SAFETRACK_FUZZ_CHECK(back->can_id == r.can_id);
  SAFETRACK_FUZZ_CHECK(back->error_frame == r.error_frame);
  SAFETRACK_FUZZ_CHECK(back->remote == r.remote);
  SAFETRACK_FUZZ_CHECK(back->fd == r.fd);
  SAFETRACK_FUZZ_CHECK(back->length == r.length);
  SAFETRACK_FUZZ_CHECK(back->data == r.data);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  tool::AnalyzerOptions options;
  options.print_frames = false;
  options.min_gap_ms = 5.0;
  tool::Analyzer analyzer(options, nullptr);
  std::uint64_t records = 0;
  std::uint64_t unparsable = 0;
  std::size_t pos = 0;
  std::size_t line_no = 0;
  while (pos < text.size()) {
    const std::size_t end = std::min(text.find('\n', pos), text.size());
    const std::string_view line = text.substr(pos, end - pos);
    pos = end + 1;
    analyzer.on_log_line(line, ++line_no);  // what safetrack-can-decode --log does
    if (can::is_candump_comment(line)) continue;
    const auto rec = can::parse_candump_line(line);
    if (rec) {
      check_record(*rec);
      ++records;
    } else {
      SAFETRACK_FUZZ_CHECK(!rec.error().empty());
      ++unparsable;
    }
  }
  const tool::Summary& s = analyzer.summary();
  // Every record is one frame of the summary, or an error line (FD or remote with a safetrack id).
  SAFETRACK_FUZZ_CHECK(s.safety_frames + s.status_frames + s.other_frames + s.error_frames <=
                       records);
  SAFETRACK_FUZZ_CHECK(s.safety_frames + s.status_frames + s.other_frames + s.error_frames +
                           s.decode_errors >=
                       records + unparsable);
  SAFETRACK_FUZZ_CHECK(s.commands[0] + s.commands[1] + s.commands[2] <= s.safety_frames);
  (void)analyzer.summary_line();
  return 0;
}
