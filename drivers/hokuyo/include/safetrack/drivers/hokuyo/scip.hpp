#pragma once
// SCIP 2.0, the line protocol of Hokuyo's scanning rangefinders (UST-10LX/20LX, UTM-30LX-EW,
// URG-04LX), without any I/O: checksums, the 2/3/4-character value encoding, status codes and
// the command encoders. Replies are parsed by scip_reply.hpp, reassembled from TCP reads by
// reply_framer.hpp and written (device side, for the emulator) by scip_writer.hpp.
//
// Wire format (LF ends every line; a reply ends with an empty line):
//
//   command   MD0000108001000[;tag]\n           echo   MD0000108001000[;tag]\n
//                                               status 99b\n         2 chars + checksum
//                                               time   m2@0?\n       4 chars (24-bit ms) + sum
//                                               data   <=64 chars + checksum\n  (repeated)
//                                                      \n            end of the reply
//
// Checksum char = ((sum of the line's bytes before it) & 0x3F) + 0x30; in `KEY:value;c` lines of
// VV/PP/II the `;` is excluded. A value is 2, 3 or 4 chars of 6 bits each (+0x30), most
// significant first: 12, 18 or 24 bits.
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

#include "safetrack/core/expected.hpp"

namespace safetrack::drivers::hokuyo {

/// The TCP port of every Ethernet Hokuyo.
inline constexpr std::uint16_t kDefaultPort = 10940;
/// Longest data line: 64 encoded chars, then the checksum char.
inline constexpr std::size_t kMaxDataChars = 64;
/// The device clock counts milliseconds in 24 bits and wraps after 2^24 ms (about 4.66 h).
inline constexpr std::uint32_t kTimestampModulus = 1U << 24;
/// Longest tag a command may carry (`;tag`).
inline constexpr std::size_t kMaxTagChars = 16;

/// Why a reply (or part of one) could not be parsed. Every value is counted by the driver.
enum class ParseError : std::uint8_t {
  kEmpty,               ///< no bytes, or only empty lines
  kTruncated,           ///< the reply ends before its empty line / a required line
  kBadEcho,             ///< first line is not a command echo
  kUnexpectedCommand,   ///< a valid echo, but not of the command this parser handles
  kBadStatusLine,       ///< the status line is not 2 chars + checksum
  kBadChecksum,         ///< a line's checksum char does not match its bytes
  kBadTimestamp,        ///< the time stamp line is not 4 chars + checksum
  kBadEncoding,         ///< a char outside the 6-bit alphabet 0x30..0x6F
  kLineTooLong,         ///< a data line of more than 64 chars + checksum
  kCountMismatch,       ///< the data does not hold exactly the steps the echo asked for
  kStorageTooSmall,     ///< more values than the caller's storage holds
  kBadKeyValue,         ///< a VV/PP/II line that is not `KEY:value;c`
  kMissingKey,          ///< a PP key the driver needs is absent
  kBadNumber,           ///< a PP value that is not a decimal number in range
  kInconsistentParams,  ///< PP values that contradict each other (e.g. AMIN > AMAX)
  kErrorStatus,         ///< VV/PP/II/TM1 answered with an error status (see its header)
};
std::string_view to_string(ParseError e);

// -------------------------------------------------------------------------------------------
// Checksum and value encoding

/// The checksum char of `bytes`.
constexpr char checksum(std::string_view bytes) {
  unsigned sum = 0;
  for (const char c : bytes) sum += static_cast<unsigned char>(c);
  return static_cast<char>((sum & 0x3FU) + 0x30U);
}

/// Whether `c` is one of the 64 chars of the value encoding.
constexpr bool is_encoding_char(char c) {
  return static_cast<unsigned char>(c) >= 0x30 && static_cast<unsigned char>(c) <= 0x6F;
}

/// Decodes 1 to 4 encoding chars, most significant first.
inline Expected<std::uint32_t, ParseError> decode(std::string_view chars) {
  if (chars.empty() || chars.size() > 4) return Unexpected{ParseError::kBadEncoding};
  std::uint32_t v = 0;
  for (const char c : chars) {
    if (!is_encoding_char(c)) return Unexpected{ParseError::kBadEncoding};
    v = (v << 6U) | (static_cast<unsigned char>(c) - 0x30U);
  }
  return v;
}

/// Encodes the low 6 x out.size() bits of `value` into `out` (1 to 4 chars).
/// @return false (and writes nothing) when out.size() is not 1..4 or the value does not fit.
constexpr bool encode(std::uint32_t value, std::span<char> out) {
  const std::size_t n = out.size();
  if (n == 0 || n > 4) return false;
  if (n < 4 && value >= (1U << (6U * n))) return false;
  if (n == 4 && value >= (1U << 24U)) return false;
  for (std::size_t i = 0; i < n; ++i) {
    out[n - 1 - i] = static_cast<char>((value & 0x3FU) + 0x30U);
    value >>= 6U;
  }
  return true;
}

// -------------------------------------------------------------------------------------------
// Status codes

/// What a reply's 2-char status means. The 01..07 parameter codes and a few others depend on
/// the command; classify_status() knows the exceptions.
enum class StatusKind : std::uint8_t {
  kOk,              ///< 00 (and BM 02 "already on")
  kDataFollows,     ///< 99: a streamed scan follows
  kParameterError,  ///< 01..07: the command's parameters were rejected
  kUnknownCommand,  ///< 0E
  kLaserOff,        ///< 10: laser off / command denied in this state
  kStopped,         ///< 21..49: measurement stopped by the device
  kHardwareFault,   ///< 50..97 (and BM 01 "laser malfunction")
  kResumed,         ///< 98: measurement resumed after a recoverable error
  kUnrecognised,    ///< any other code
};
std::string_view to_string(StatusKind k);

struct DeviceStatus {
  std::array<char, 2> code{'0', '0'};
  StatusKind kind{StatusKind::kOk};

  std::string_view code_view() const { return {code.data(), code.size()}; }
  /// Whether the command succeeded (00, 99, 98, or a benign command-specific code).
  bool ok() const {
    return kind == StatusKind::kOk || kind == StatusKind::kDataFollows ||
           kind == StatusKind::kResumed;
  }
};

/// Classifies status `code` of a reply to `command` (the echo's first two chars, e.g. "BM").
StatusKind classify_status(std::string_view command, std::array<char, 2> code);

// -------------------------------------------------------------------------------------------
// Commands

/// One encoded command line, LF included; at most 2 + 13 + 1 + 16 + 1 bytes.
struct CommandBytes {
  std::array<char, 40> bytes{};
  std::uint8_t size{0};

  std::string_view view() const { return {bytes.data(), size}; }
  std::span<const std::byte> as_bytes() const {
    return std::as_bytes(std::span<const char>(bytes.data(), size));
  }
};

/// Commands without parameters.
enum class SimpleCommand : std::uint8_t {
  kVersion,          ///< VV
  kParameters,       ///< PP
  kState,            ///< II
  kLaserOn,          ///< BM
  kLaserOff,         ///< QT (also stops streaming)
  kReset,            ///< RS
  kPartialReset,     ///< RT
  kTimeAdjustEnter,  ///< TM0
  kTimeAdjustRead,   ///< TM1
  kTimeAdjustLeave,  ///< TM2
};
/// The command's text without LF, e.g. "TM1".
std::string_view command_text(SimpleCommand c);

/// The scan commands: continuous (MD/MS/ME) or single (GD/GS/GE), by encoding.
enum class ScanCommand : std::uint8_t {
  kMD,  ///< continuous, 3-char ranges
  kMS,  ///< continuous, 2-char ranges
  kME,  ///< continuous, 3-char range + 3-char intensity per step
  kGD,  ///< single, 3-char ranges
  kGS,  ///< single, 2-char ranges
  kGE,  ///< single, 3-char range + 3-char intensity
};
std::string_view command_text(ScanCommand c);
constexpr bool is_continuous(ScanCommand c) {
  return c == ScanCommand::kMD || c == ScanCommand::kMS || c == ScanCommand::kME;
}
constexpr bool has_intensity(ScanCommand c) {
  return c == ScanCommand::kME || c == ScanCommand::kGE;
}
/// Chars per range value (2 or 3); ME/GE add as many again for the intensity.
constexpr std::size_t range_chars(ScanCommand c) {
  return (c == ScanCommand::kMS || c == ScanCommand::kGS) ? 2 : 3;
}
/// Chars per step in the data block.
constexpr std::size_t chars_per_step(ScanCommand c) {
  return has_intensity(c) ? 2 * range_chars(c) : range_chars(c);
}

/// A scan request. Steps are device steps (PP's AMIN..AMAX); `cluster` steps are merged into
/// one value (0 means 1); `skip` scans are skipped between two sent scans (continuous only);
/// `scan_count` scans are sent, 0 = until QT (continuous only, it counts down in the echoes).
struct ScanRequest {
  ScanCommand command{ScanCommand::kMD};
  std::uint16_t start_step{0};
  std::uint16_t end_step{0};
  std::uint8_t cluster{1};
  std::uint8_t skip{0};
  std::uint8_t scan_count{0};
};

/// Number of values a reply to a request over [start, end] with `cluster` carries.
constexpr std::size_t value_count(std::uint16_t start_step, std::uint16_t end_step,
                                  std::uint8_t cluster) {
  if (end_step < start_step) return 0;
  const std::size_t c = cluster == 0 ? 1 : cluster;
  return static_cast<std::size_t>(end_step - start_step) / c + 1;
}

enum class CommandError : std::uint8_t {
  kStepOutOfRange,   ///< a step above 9999, or end before start
  kClusterTooLarge,  ///< above 99
  kSkipTooLarge,     ///< above 9
  kCountTooLarge,    ///< above 99
  kBadTag,           ///< longer than 16 chars, or a char that is not printable ASCII or is ';'
};
std::string_view to_string(CommandError e);

/// `VV\n`, `TM1\n`, ... with an optional `;tag`.
Expected<CommandBytes, CommandError> encode_command(SimpleCommand c, std::string_view tag = {});
/// `MDssssEEEEccsnn\n` (continuous) or `GDssssEEEEcc\n` (single), with an optional `;tag`.
Expected<CommandBytes, CommandError> encode_command(const ScanRequest& r,
                                                    std::string_view tag = {});

/// The bytes of a span as chars (the protocol is ASCII).
inline std::string_view as_text(std::span<const std::byte> bytes) {
  return {reinterpret_cast<const char*>(bytes.data()), bytes.size()};
}

}  // namespace safetrack::drivers::hokuyo
