#pragma once
// Pure parsers of complete SCIP 2.0 replies (as ReplyFramer hands them out): span of bytes in,
// Expected<Frame, ParseError> out. Every line's checksum is verified; none of them allocates.
//
// A reply: echo line, status line (2 chars + checksum), body lines, empty line.
//   - VV/PP/II bodies are `KEY:value;c` lines (checksum over `KEY:value`);
//   - GD/GS/GE (status 00) and MD/MS/ME (status 99) bodies are a time stamp line (4 chars +
//     checksum) and data lines (<= 64 chars + checksum) whose chars, concatenated, encode the
//     steps; MD/MS/ME also answer the command itself with `00` and no body.
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

#include "safetrack/core/expected.hpp"
#include "safetrack/drivers/hokuyo/scip.hpp"

namespace safetrack::drivers::hokuyo {

/// A short string kept inline (device texts are short; longer ones are cut).
template <std::size_t N>
struct FixedText {
  std::array<char, N> chars{};
  std::uint8_t size{0};
  static_assert(N <= 255);

  void assign(std::string_view s) {
    size = static_cast<std::uint8_t>(s.size() < N ? s.size() : N);
    for (std::size_t i = 0; i < size; ++i) chars[i] = s[i];
  }
  std::string_view view() const { return {chars.data(), size}; }
};

/// Echo and status of any reply.
struct ReplyHeader {
  std::string_view echo;     ///< the first line, tag included, e.g. "MD0000108001000"
  std::string_view command;  ///< its first two chars, e.g. "MD"
  std::string_view tag;      ///< after ';' in the echo, empty when none
  DeviceStatus status;
  std::string_view body;  ///< the lines after the status line, LFs included, end excluded
};

/// Checks framing (terminating empty line), echo and status line of a reply.
Expected<ReplyHeader, ParseError> parse_reply_header(std::span<const std::byte> reply);

/// Splits text into lines; a line never includes its LF nor a CR right before it.
class LineCursor {
 public:
  explicit LineCursor(std::string_view text) : rest_(text) {}
  /// @return false at the end of the text.
  bool next(std::string_view& line);

 private:
  std::string_view rest_;
};

/// Verifies a `KEY:value;c` line and splits it.
struct KeyValue {
  std::string_view key;
  std::string_view value;
};
Expected<KeyValue, ParseError> parse_key_value_line(std::string_view line);
/// Verifies a data line (`payload c`) and returns its payload.
Expected<std::string_view, ParseError> parse_data_line(std::string_view line);

// -------------------------------------------------------------------------------------------
// VV, PP, II

struct VersionInfo {       ///< VV
  FixedText<64> vendor;    ///< VEND
  FixedText<64> product;   ///< PROD
  FixedText<64> firmware;  ///< FIRM
  FixedText<32> protocol;  ///< PROT, e.g. "SCIP 2.0"
  FixedText<32> serial;    ///< SERI
};

/// PP: the real scan geometry of the connected device. The driver uses these, never config.
struct SensorParameters {
  FixedText<32> model;        ///< MODL
  std::uint32_t dmin_mm{0};   ///< DMIN: values below are error codes, not ranges
  std::uint32_t dmax_mm{0};   ///< DMAX
  std::uint32_t ares{0};      ///< ARES: steps per full revolution
  std::uint32_t amin{0};      ///< AMIN: first measurable step
  std::uint32_t amax{0};      ///< AMAX: last measurable step
  std::uint32_t afrt{0};      ///< AFRT: the step pointing forward (0 rad)
  std::uint32_t scan_rpm{0};  ///< SCAN: motor speed [1/min]

  /// Scan period [s] (60 / SCAN).
  double scan_period_s() const { return 60.0 / static_cast<double>(scan_rpm); }
  /// Time between two steps [s].
  double step_time_s() const { return scan_period_s() / static_cast<double>(ares); }
};

struct SensorState {     ///< II
  FixedText<32> model;   ///< MODL
  bool laser_on{false};  ///< LASR: "ON"
  FixedText<64> motor;   ///< SCSP
  FixedText<64> mode;    ///< MESM
  FixedText<64> status;  ///< STAT, e.g. "Sensor works well."
};

/// Largest AMAX - AMIN + 1 accepted (UTM/UST: 1081, URG-04LX: 726).
inline constexpr std::size_t kMaxSteps = 2048;

Expected<VersionInfo, ParseError> parse_version_reply(std::span<const std::byte> reply);
/// Also checks consistency: all of DMIN, DMAX, ARES, AMIN, AMAX, AFRT, SCAN present,
/// AMIN <= AFRT <= AMAX < ARES, AMAX - AMIN < kMaxSteps, DMIN < DMAX, SCAN > 0.
Expected<SensorParameters, ParseError> parse_parameters_reply(std::span<const std::byte> reply);
Expected<SensorState, ParseError> parse_state_reply(std::span<const std::byte> reply);

// -------------------------------------------------------------------------------------------
// Scan data: MD/MS/ME/GD/GS/GE

/// The echo of a scan command, e.g. MD 0000 1080 01 0 00.
struct ScanEcho {
  ScanRequest request;  ///< for continuous commands `scan_count` is the remaining count
};
Expected<ScanEcho, ParseError> parse_scan_echo(std::string_view echo);

struct ScanReply {
  ScanEcho echo;
  DeviceStatus status;
  /// False for the answer to the command itself (MD... 00) and for error statuses.
  bool has_data{false};
  std::uint32_t timestamp_ms{0};               ///< 24-bit device clock [ms]
  std::span<const std::uint32_t> ranges_mm;    ///< raw values; below DMIN = error codes
  std::span<const std::uint32_t> intensities;  ///< ME/GE only
};

/// Parses a scan reply into the caller's storage (`intensities` may be empty unless the reply
/// is ME/GE). A reply with an error status is not a ParseError: has_data is false.
/// @note Never allocates; the returned spans view the storage.
Expected<ScanReply, ParseError> parse_scan_reply(std::span<const std::byte> reply,
                                                 std::span<std::uint32_t> ranges_mm,
                                                 std::span<std::uint32_t> intensities);

/// The reply to TM1: the device time [ms].
Expected<std::uint32_t, ParseError> parse_time_reply(std::span<const std::byte> reply);

}  // namespace safetrack::drivers::hokuyo
