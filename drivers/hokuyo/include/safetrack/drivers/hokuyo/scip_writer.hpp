#pragma once
// The device side of SCIP 2.0: writes replies into a caller's buffer (for the emulator, the
// tests and the benchmark). Never allocates; a reply that does not fit sets ok() to false.
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

#include "safetrack/drivers/hokuyo/scip.hpp"

namespace safetrack::drivers::hokuyo {

class ReplyWriter {
 public:
  explicit ReplyWriter(std::span<char> out) : out_(out) {}

  /// A line without checksum (the echo): `text LF`.
  ReplyWriter& echo(std::string_view text);
  /// The status line: 2 chars, their checksum, LF.
  ReplyWriter& status(std::string_view code);
  /// `KEY:value;c LF` with the checksum over `KEY:value`.
  ReplyWriter& key_value(std::string_view key, std::string_view value);
  /// The 4-char time stamp line [ms, 24 bits].
  ReplyWriter& timestamp(std::uint32_t ms);
  /// The data block: each range (and intensity, when given: same size) in `chars` chars, the
  /// whole string cut every 64 chars, each piece with its checksum and LF. Values too large for
  /// `chars` chars are clamped to the largest encodable value.
  ReplyWriter& data(std::span<const std::uint32_t> ranges,
                    std::span<const std::uint32_t> intensities, std::size_t chars);
  /// The empty line that ends a reply.
  ReplyWriter& end();

  bool ok() const { return ok_; }
  std::size_t size() const { return size_; }
  std::string_view view() const { return {out_.data(), size_}; }

 private:
  void put(char c);
  void put(std::string_view s);

  std::span<char> out_;
  std::size_t size_{0};
  bool ok_{true};
};

/// Bytes of a scan reply with `values` steps of `chars_per_step` chars and an echo of
/// `echo_chars` chars (with data: echo, status, time, data lines, end).
constexpr std::size_t scan_reply_bytes(std::size_t echo_chars, std::size_t values,
                                       std::size_t chars_per_step) {
  const std::size_t data = values * chars_per_step;
  const std::size_t lines = (data + kMaxDataChars - 1) / kMaxDataChars;
  return echo_chars + 1 + 4 + 6 + data + 2 * lines + 1;
}

}  // namespace safetrack::drivers::hokuyo
