#pragma once
// SICK CoLa telegrams, pure and allocation-free: framing (CoLa-B binary and CoLa-A ASCII), a
// Framer that reassembles telegrams from TCP reads, the command encoder and the answer parsers.
// No I/O here: the transport (sick_driver.hpp) and the emulator (tools/sick-emulator) feed bytes
// in.
//
//   CoLa-B:  02 02 02 02 | u32 BE length L | payload (L bytes) | u8 XOR of the payload
//   CoLa-A:  02 | payload (ASCII) | 03
//   payload: "sXX" ' ' name [' ' parameters]    e.g. "sEN LMDscandata" 0x20 0x01
//
// In CoLa-B the parameters are big-endian binary and follow the single space after the name;
// in CoLa-A every parameter is one space-separated token: hex unless it starts with '+' or '-'
// (decimal); a string is "<len-hex> <chars>" and its chars may contain spaces.
//
// Every function returns errors as values; none throws, none reads outside its input.
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

#include "safetrack/core/expected.hpp"

namespace safetrack::drivers::sick {

enum class Encoding : std::uint8_t { kColaB, kColaA };

/// Why a telegram could not be decoded.
enum class ParseError : std::uint8_t {
  kTruncated,          ///< the telegram ends before a field it announces
  kBadFraming,         ///< missing STX/ETX or CoLa-B magic, or a length that does not match
  kBadChecksum,        ///< CoLa-B XOR checksum mismatch
  kBadCommandType,     ///< payload does not start with a known "sXX" command type
  kUnexpectedCommand,  ///< well-formed, but not the telegram this parser decodes
  kBadToken,           ///< CoLa-A: not a number / wrong characters
  kValueOutOfRange,    ///< a number does not fit its field
  kTooManyChannels,    ///< more channels or encoders than the fixed capacity
  kBadChannel,         ///< a channel with an unknown name or impossible geometry
};
std::string_view to_string(ParseError e);

/// Command type: the first three characters of every payload.
enum class CommandType : std::uint8_t {
  kSRN,  ///< read by name (request)
  kSRA,  ///< read answer
  kSWN,  ///< write by name
  kSWA,  ///< write answer
  kSMN,  ///< method call
  kSAN,  ///< method answer
  kSMA,  ///< method accepted (answer follows later)
  kSEN,  ///< event (un)subscription
  kSEA,  ///< event answer
  kSSN,  ///< event data (streamed LMDscandata)
  kSFA,  ///< error answer: "sFA <code>"
};
std::string_view to_string(CommandType t);

/// A decoded payload: views into the caller's bytes.
struct Telegram {
  CommandType type{CommandType::kSRN};
  std::string_view name;              ///< e.g. "LMDscandata"; empty for sFA
  std::span<const std::byte> params;  ///< everything after "name " (binary or ASCII tokens)
  Encoding encoding{Encoding::kColaB};
};

/// Splits a payload (framing already removed) into type, name and parameters.
Expected<Telegram, ParseError> split_telegram(std::span<const std::byte> payload, Encoding enc);

/// Removes the framing of exactly one complete telegram (checksum checked) and returns its payload.
Expected<std::span<const std::byte>, ParseError> unframe(std::span<const std::byte> frame,
                                                         Encoding enc);

/// XOR of all bytes (the CoLa-B checksum).
std::uint8_t xor_checksum(std::span<const std::byte> bytes);

// ------------------------------------------------------------------------------------------
// Error answers

/// Device error codes of "sFA <code>" (SOPAS error numbers).
enum class SopasError : std::uint16_t {
  kOk = 0,
  kMethodAccessDenied = 1,  ///< method needs a higher user level (log in first)
  kMethodUnknownIndex = 2,
  kVariableUnknownIndex = 3,  ///< unknown variable name
  kLocalConditionFailed = 4,  ///< value not accepted in the current state
  kInvalidData = 5,
  kUnknownError = 6,
  kBufferOverflow = 7,
  kBufferUnderflow = 8,
  kUnknownType = 9,
  kVariableWriteAccessDenied = 10,
  kUnknownCmdForNameserver = 11,
  kUnknownColaCommand = 12,
  kMethodServerBusy = 13,
  kFlexOutOfBounds = 14,
  kEventRegUnknownIndex = 15,
  kColaAValueOverflow = 16,
  kColaAInvalidCharacter = 17,
  kOsaiNoMessage = 18,
  kOsaiNoAnswerMessage = 19,
  kInternal = 20,
  kHubAddressCorrupted = 21,
  kHubAddressDecoding = 22,
  kHubAddressAddressExceeded = 23,
  kHubAddressBlankExpected = 24,
  kAsyncMethodsSuppressed = 25,
  kComplexArraysNotSupported = 26,
  kUnknownCode = 0xFFFF,  ///< a code outside this table (the raw code is kept by the caller)
};
std::string_view to_string(SopasError e);
SopasError sopas_error_from_code(std::uint32_t code);

/// An "sFA" telegram's error: the named code and the raw number.
struct DeviceError {
  SopasError error{SopasError::kOk};
  std::uint32_t code{0};
};
Expected<DeviceError, ParseError> parse_error_answer(const Telegram& t);

// ------------------------------------------------------------------------------------------
// Answers of the start-up sequence

/// The first parameter of an answer read as an unsigned byte, e.g. "sAN SetAccessMode 01" -> 1,
/// "sAN LMCstartmeas 00" -> 0, "sEA LMDscandata 01" -> 1. Checks type and name.
Expected<std::uint8_t, ParseError> parse_answer_byte(const Telegram& t, CommandType type,
                                                     std::string_view name);

/// One sector of "sRA LMPoutputRange" (all angles in 1/10000 degree, device convention).
struct OutputRange {
  std::uint32_t resolution_1e4deg{0};
  std::int32_t start_1e4deg{0};
  std::int32_t stop_1e4deg{0};
};
struct OutputRangeAnswer {
  static constexpr std::size_t kMaxSectors = 4;
  std::uint16_t sector_count{0};
  std::array<OutputRange, kMaxSectors> sectors{};
};
Expected<OutputRangeAnswer, ParseError> parse_output_range(const Telegram& t);

/// "sRA DeviceIdent": the device's name (e.g. "TiM5xx", "LMS1xxxx") and firmware version, read
/// at connect so that a device that is not the configured kind is refused before it streams.
/// CoLa-B carries each string as u16 length + chars, CoLa-A as "<len-hex> <chars>".
struct DeviceIdent {
  std::string_view name;  ///< views into the telegram
  std::string_view version;
};
Expected<DeviceIdent, ParseError> parse_device_ident(const Telegram& t);

// ------------------------------------------------------------------------------------------
// Encoder

enum class EncodeError : std::uint8_t {
  kBufferTooSmall,
  kBadValue,  ///< a value the encoding cannot carry (e.g. string too long, binary raw token)
};
std::string_view to_string(EncodeError e);

/// Writes one framed telegram into a caller buffer. Call command(), then the parameters in order,
/// then finish(). Nothing allocates; an overflow is remembered and reported by finish().
class TelegramWriter {
 public:
  TelegramWriter(std::span<std::byte> out, Encoding enc);

  /// "sMN SetAccessMode": the command type and name.
  TelegramWriter& command(std::string_view type_and_name);
  TelegramWriter& u8(std::uint8_t v);
  TelegramWriter& u16(std::uint16_t v);
  TelegramWriter& u32(std::uint32_t v);
  TelegramWriter& i32(std::int32_t v);  ///< CoLa-A: hex of the two's complement, like devices
  TelegramWriter& f32(float v);         ///< CoLa-A: hex of the IEEE-754 bits
  /// CoLa-A: one literal token (e.g. "03"); CoLa-B: not allowed (kBadValue).
  TelegramWriter& token(std::string_view text);
  /// Fixed-width characters: CoLa-B raw bytes, CoLa-A one token (e.g. channel name "DIST1").
  TelegramWriter& chars(std::string_view text);
  /// A length-prefixed string: CoLa-B u8 length + chars, CoLa-A "<len-hex> <chars>".
  TelegramWriter& string(std::string_view text);
  /// Raw bytes appended as they are (to build deliberately broken telegrams in tests).
  TelegramWriter& raw(std::span<const std::byte> bytes);

  /// Frames the telegram. @return its total size in bytes (framing included).
  Expected<std::size_t, EncodeError> finish();

 private:
  void put(std::byte b);
  void put_text(std::string_view s);
  void separator();  ///< the space before a parameter
  void hex(std::uint64_t v);

  std::span<std::byte> out_;
  Encoding enc_;
  std::size_t pos_{0};
  bool first_param_{true};
  bool overflow_{false};
  bool bad_value_{false};
};

/// Level 3 ("authorized client") and its password hash F4724744, as SICK's tools send it.
inline constexpr std::uint8_t kAccessLevelAuthorizedClient = 3;
inline constexpr std::uint32_t kPasswordAuthorizedClient = 0xF4724744;

/// The requests of the start-up sequence, framed. @return the telegram size.
Expected<std::size_t, EncodeError> encode_set_access_mode(
    std::span<std::byte> out, Encoding enc, std::uint8_t level = kAccessLevelAuthorizedClient,
    std::uint32_t password = kPasswordAuthorizedClient);
Expected<std::size_t, EncodeError> encode_read_output_range(std::span<std::byte> out, Encoding enc);
Expected<std::size_t, EncodeError> encode_read_device_ident(std::span<std::byte> out, Encoding enc);
Expected<std::size_t, EncodeError> encode_start_measurement(std::span<std::byte> out, Encoding enc);
Expected<std::size_t, EncodeError> encode_run(std::span<std::byte> out, Encoding enc);
Expected<std::size_t, EncodeError> encode_scan_subscription(std::span<std::byte> out, Encoding enc,
                                                            bool subscribe);

// ------------------------------------------------------------------------------------------
// Framer

struct FramerCounters {
  std::uint64_t telegrams{0};      ///< complete telegrams returned
  std::uint64_t bad_checksums{0};  ///< CoLa-B telegrams dropped for their checksum
  std::uint64_t oversize{0};       ///< telegrams longer than the capacity, dropped
  std::uint64_t garbage_bytes{0};  ///< bytes skipped while looking for a telegram start
};

/// Reassembles telegrams from a byte stream split arbitrarily (TCP reads), with a fixed-capacity
/// buffer allocated once. After garbage, a bad checksum or an oversize length it resynchronises
/// on the next start marker.
///
///   [consumed | pending bytes | free space]      write_area() = free space (compacts first)
///    ^0        ^head_          ^tail_      ^capacity
class Framer {
 public:
  /// @note Allocates `capacity` bytes here, never afterwards.
  explicit Framer(Encoding enc, std::size_t capacity = 65536);

  /// Free space to read into (moves pending bytes to the front first). Invalidates the views
  /// returned by next(). Empty only if one pending partial telegram fills the whole buffer,
  /// which next() resolves by dropping it as oversize.
  std::span<std::byte> write_area();
  /// Declares `n` bytes of write_area() filled.
  void commit(std::size_t n);
  /// Copies bytes in (write_area + commit). @return how many fitted.
  std::size_t push(std::span<const std::byte> bytes);

  /// The payload of the next complete telegram (framing removed, checksum verified), or an empty
  /// span when none is complete yet. Valid until the next write_area()/push()/reset().
  std::span<const std::byte> next();

  /// Drops everything pending (after a reconnect).
  void reset();
  std::size_t pending() const { return tail_ - head_; }
  std::size_t capacity() const { return buffer_.size(); }
  Encoding encoding() const { return enc_; }
  const FramerCounters& counters() const { return counters_; }

 private:
  std::span<const std::byte> next_cola_b();
  std::span<const std::byte> next_cola_a();
  void skip_garbage(std::size_t n);

  Encoding enc_;
  std::vector<std::byte> buffer_;
  std::size_t head_{0};
  std::size_t tail_{0};
  FramerCounters counters_;
};

/// Size of a CoLa-B frame's overhead: magic (4) + length (4) + checksum (1).
inline constexpr std::size_t kColaBOverhead = 9;

}  // namespace safetrack::drivers::sick
