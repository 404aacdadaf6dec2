#pragma once
// The checking core of safetrack-can-decode: feed it frames with their receive times, it prints
// one line per frame and keeps the summary. Separate from main.cpp so that the same code checks
// a candump log and a live interface.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>

#include "safetrack/ipc/can/can_socket.hpp"
#include "safetrack/ipc/can/candump_log.hpp"
#include "safetrack/ipc/can/frame_codec.hpp"

namespace safetrack::tools::can_decode {

struct AnalyzerOptions {
  std::uint32_t safety_id{0x0A0};
  std::uint32_t status_id{0x0A1};
  std::uint16_t safety_data_id{0x5354};
  std::uint16_t status_data_id{0x5355};
  double period_ms{20.0};
  double max_gap_ms{60.0};  ///< a larger gap between safety frames is a timing error
  double min_gap_ms{0.0};   ///< a smaller gap is a timing error (0 = not checked)
  /// The receiver's tolerance (FrameCheckerParams::max_lost): a larger counter jump is a wrong
  /// sequence rather than a loss. Either way the tool counts it as a counter error.
  std::uint8_t max_lost{2};
  std::uint64_t min_frames{1};  ///< fewer safety frames than this is an error
  bool print_frames{true};
};

struct Summary {
  std::uint64_t safety_frames{0};
  std::uint64_t status_frames{0};
  std::uint64_t other_frames{0};
  std::uint64_t error_frames{0};    ///< CAN error frames seen on the bus
  std::uint64_t crc_errors{0};      ///< safety and status frames failing their CRC
  std::uint64_t decode_errors{0};   ///< other field / length errors
  std::uint64_t counter_errors{0};  ///< frames repeated, out of sequence, or after a loss
  std::uint64_t lost{0};            ///< frames lost according to the counters
  std::uint64_t timing_errors{0};   ///< gaps outside [min_gap_ms, max_gap_ms]
  std::uint64_t commands[3]{};      ///< run, slow, protective_stop
  double max_gap_ms{0.0};
  double min_gap_ms{0.0};
  double gap_sum_ms{0.0};
  std::uint64_t gaps{0};
  std::int64_t first_ns{0};
  std::int64_t last_ns{0};

  std::uint64_t errors() const {
    return error_frames + crc_errors + decode_errors + counter_errors + timing_errors;
  }
};

/// The frame of a log record (classic CAN: data beyond 8 bytes is cut off).
ipc::can::CanFrame to_frame(const ipc::can::CandumpRecord& record);

class Analyzer {
 public:
  Analyzer(const AnalyzerOptions& options, std::FILE* out);

  /// One frame received at `stamp_ns` (any clock, consistent within a run) on `interface`.
  void on_frame(std::int64_t stamp_ns, std::string_view interface, const ipc::can::CanFrame& f);
  /// A line of the input that is not a frame (prints it as an error and counts it).
  void on_unparsable(std::string_view what);
  /// Line `line_no` of a candump -L log: comments are skipped; an unparsable line, and a CAN FD
  /// or remote frame with the safety or status id, is an error; any other record a frame.
  void on_log_line(std::string_view line, std::size_t line_no);

  const Summary& summary() const { return summary_; }
  /// No error and at least min_frames safety frames.
  bool ok() const {
    return summary_.errors() == 0 && summary_.safety_frames >= options_.min_frames;
  }
  /// "summary: key=value ..." (one line, no newline).
  std::string summary_line() const;

 private:
  void safety(std::int64_t stamp_ns, const std::string& head, const ipc::can::CanFrame& f);
  void status(const std::string& head, const ipc::can::CanFrame& f);
  void print(const std::string& line);

  AnalyzerOptions options_;
  std::FILE* out_;
  Summary summary_;
  ipc::can::FrameChecker checker_;
  bool have_safety_{false};
  std::int64_t last_safety_ns_{0};
  bool have_status_{false};
  std::uint8_t last_status_counter_{0};
};

}  // namespace safetrack::tools::can_decode
