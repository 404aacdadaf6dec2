#pragma once
// Parser of `candump -L` log lines (can-utils' log file format, also read by canplayer):
//
//   (1700000000.123456) can0 0A0#5A01FA0000FFFF00
//   (1700000000.143456) can0 12345678#DEADBEEF      <- 8 hex digits: extended (29-bit) id
//   (1700000000.163456) can0 20000040#0000000000000000   <- CAN_ERR_FLAG set: error frame
//   (1700000000.183456) can0 123#R                  <- remote frame
//   (1700000000.203456) can0 123##1DEADBEEF         <- CAN FD frame (flags nibble, then data)
//
// Pure code (no I/O): the caller reads the lines.
#include <array>
#include <cstdint>
#include <string>
#include <string_view>

#include "safetrack/core/expected.hpp"

namespace safetrack::ipc::can {

struct CandumpRecord {
  std::int64_t stamp_ns{0};  ///< the log's timestamp (candump: the receiving host's clock) [ns]
  std::string interface;
  std::uint32_t can_id{0};  ///< without flags
  bool extended{false};     ///< 29-bit id (8 hex digits in the log)
  bool error_frame{false};  ///< CAN_ERR_FLAG set; can_id then holds the error class bits
  bool remote{false};       ///< RTR frame (no data)
  bool fd{false};           ///< CAN FD frame
  std::uint8_t length{0};   ///< data bytes
  std::array<std::uint8_t, 64> data{};
};

/// Parses one line. @return the record, or a message saying what is wrong with the line.
/// Leading and trailing white space is ignored; empty lines and lines starting with '#' are
/// errors too (callers skip them first, see is_candump_comment()).
Expected<CandumpRecord, std::string> parse_candump_line(std::string_view line);

/// True for lines a log reader skips: empty, only white space, or a '#' comment.
bool is_candump_comment(std::string_view line) noexcept;

/// Formats a record as a `candump -L` line (no newline), e.g. for writing test logs.
std::string format_candump_line(const CandumpRecord& record);

}  // namespace safetrack::ipc::can
