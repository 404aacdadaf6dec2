#pragma once
// The LMDscandata telegram ("sSN LMDscandata" streamed, "sRA LMDscandata" polled) in both
// encodings: a pure parser returning views into the telegram, and the matching encoder (used by
// the emulator, the tests and the benchmark).
//
// Field order (binary offsets counted from the first 02 of a CoLa-B frame):
//   24 u16 version | 26 u16 device number | 28 u32 serial | 32 2xu8 device status
//   34 u16 telegram counter | 36 u16 scan counter | 38 u32 time since power-on [us]
//   42 u32 time of transmission [us] | 46 2xu8 inputs | 48 2xu8 outputs | 50 u16 layer angle
//   52 u32 scan frequency [1/100 Hz] | 56 u32 measurement frequency [100 Hz]
//   60 u16 encoders n, n x (u32 position, u16 speed)
//   u16 16-bit channels, each: char[5] name, f32 scale, f32 offset, i32 start [1/10000 deg],
//       u16 step [1/10000 deg], u16 count, count x u16
//   u16 8-bit channels, same header, count x u8
//   blocks, each u16 flag then content if 1: position (6 x f32, u8 rotation type),
//   name (string), comment (string), time (u16 year, u8 month day hour minute second,
//   u32 microseconds), event (char[4] type, u32 encoder position, u32 time [us], i32 angle)
#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string_view>

#include "safetrack/core/expected.hpp"
#include "safetrack/drivers/sick/cola.hpp"

namespace safetrack::drivers::sick {

inline constexpr std::size_t kMaxEncoders = 4;
inline constexpr std::size_t kMaxChannels = 12;  ///< per width: LMS5xx sends up to 5 DIST + 5 RSSI

/// What a channel carries, from its name.
enum class ChannelKind : std::uint8_t { kDistance, kRssi, kAngle, kOther };

struct Encoder {
  std::uint32_t position{0};  ///< ticks
  std::uint16_t speed{0};     ///< ticks/mm
};

/// One output channel: header fields decoded, values left in the telegram.
struct Channel {
  std::string_view name;  ///< "DIST1".."DIST5", "RSSI1".., "ANGL1"
  ChannelKind kind{ChannelKind::kOther};
  std::uint8_t echo{0};   ///< 1..5: the digit of the name (0 if none)
  std::uint8_t bits{16};  ///< 16 or 8
  float scale{1.0F};      ///< value = raw * scale (+ offset)
  float offset{0.0F};
  std::int32_t start_angle_1e4deg{0};  ///< device convention (see scan_convert.hpp)
  std::uint16_t step_1e4deg{0};
  std::uint16_t count{0};
  std::span<const std::byte> data;  ///< CoLa-B: count big-endian values; CoLa-A: count tokens
  Encoding encoding{Encoding::kColaB};

  /// Decodes the raw values into `out` (at most out.size()). @return the number written.
  std::size_t decode(std::span<std::uint16_t> out) const;
};

struct ScanPosition {
  float x{0}, y{0}, z{0}, rot_x{0}, rot_y{0}, rot_z{0};
  std::uint8_t rotation_type{0};  ///< 0 none, 1 pitch, 2 roll, 3 free
};

struct DeviceTime {
  std::uint16_t year{0};
  std::uint8_t month{0}, day{0}, hour{0}, minute{0}, second{0};
  std::uint32_t microsecond{0};
};

struct ScanEvent {
  std::string_view type;  ///< e.g. "FDIN"
  std::uint32_t encoder_position{0};
  std::uint32_t time_us{0};
  std::int32_t angle_1e4deg{0};
};

/// Every fixed field before the encoder block.
struct ScanHeader {
  std::uint16_t version{1};
  std::uint16_t device_number{0};
  std::uint32_t serial_number{0};
  std::array<std::uint8_t, 2> device_status{0, 0};  ///< 0 0 = ok; see classify_device_status
  std::uint16_t telegram_counter{0};
  std::uint16_t scan_counter{0};
  std::uint32_t time_since_power_on_us{0};  ///< at the first beam of the scan
  std::uint32_t time_of_transmission_us{0};
  std::array<std::uint8_t, 2> input_status{0, 0};
  std::array<std::uint8_t, 2> output_status{0, 0};
  std::uint16_t layer_angle{0};
  std::uint32_t scan_frequency_centihz{0};       ///< 1500 = 15 Hz
  std::uint32_t measurement_frequency_100hz{0};  ///< 162 = 16.2 kHz

  double scan_frequency_hz() const { return scan_frequency_centihz / 100.0; }
  double measurement_frequency_hz() const { return measurement_frequency_100hz * 100.0; }
};

/// The device status of a scan (ScanHeader::device_status), as SICK's telegram listing for
/// LMDscandata gives it: the second byte carries the state, as bits: 1 = device error,
/// 2 = contamination warning, 4 = contamination error (LMS1xx/LMS5xx; 5 = both errors). The
/// first byte is not an error: "1 0" is "data output while the laser is off" (LMS4000), and a
/// real LMS111/LMS511 sends it in its first frames after the start of measurement. Those scans
/// are kept: whether they hold returns is the plausibility check's business, not a fault.
struct DeviceStatusInfo {
  bool device_error{false};           ///< bit 0 of the second byte, or an undocumented bit
  bool contamination_warning{false};  ///< bit 1: measurement still valid
  bool contamination_error{false};    ///< bit 2: the window is too dirty to trust the scan
  bool laser_off{false};              ///< first byte non-zero
};
constexpr DeviceStatusInfo classify_device_status(std::array<std::uint8_t, 2> s) {
  DeviceStatusInfo i;
  // An undocumented bit is unknown: it fails closed as a device error.
  i.device_error = (s[1] & 0x01U) != 0 || (s[1] & ~0x07U) != 0;
  i.contamination_warning = (s[1] & 0x02U) != 0;
  i.contamination_error = (s[1] & 0x04U) != 0;
  i.laser_off = s[0] != 0;
  return i;
}

/// A decoded LMDscandata telegram: views into the caller's bytes (keep them alive).
struct ScanData {
  CommandType type{CommandType::kSSN};  ///< kSSN (streamed) or kSRA (polled)
  ScanHeader header;
  std::uint16_t encoder_count{0};
  std::array<Encoder, kMaxEncoders> encoders{};
  std::uint16_t channel16_count{0};
  std::array<Channel, kMaxChannels> channels16{};
  std::uint16_t channel8_count{0};
  std::array<Channel, kMaxChannels> channels8{};
  std::optional<ScanPosition> position;
  std::optional<std::string_view> name;
  std::optional<std::string_view> comment;
  std::optional<DeviceTime> time;
  std::optional<ScanEvent> event;
  std::size_t trailing_bytes{0};  ///< bytes after the event block (ignored, counted)

  std::span<const Channel> channels_16bit() const { return {channels16.data(), channel16_count}; }
  std::span<const Channel> channels_8bit() const { return {channels8.data(), channel8_count}; }
  /// The channel with this name in either width, or nullptr.
  const Channel* find(std::string_view name) const;
};

/// Decodes an LMDscandata telegram (already split). Errors: kUnexpectedCommand for any other
/// telegram, kTruncated/kBadToken/kValueOutOfRange/kTooManyChannels/kBadChannel otherwise.
Expected<ScanData, ParseError> parse_scan_data(const Telegram& t);
/// Same from a payload (framing removed).
Expected<ScanData, ParseError> parse_scan_data(std::span<const std::byte> payload, Encoding enc);

// ------------------------------------------------------------------------------------------
// Encoder

/// A channel to encode: values as raw device units.
struct ChannelSpec {
  std::string_view name{"DIST1"};
  std::uint8_t bits{16};
  float scale{1.0F};
  float offset{0.0F};
  std::int32_t start_angle_1e4deg{0};
  std::uint16_t step_1e4deg{0};
  std::span<const std::uint16_t> values;  ///< 8-bit channels: each value must be < 256
};

struct ScanDataSpec {
  CommandType type{CommandType::kSSN};
  ScanHeader header;
  std::span<const Encoder> encoders;
  std::span<const ChannelSpec> channels;  ///< 16-bit ones are written first, then 8-bit ones
  std::optional<ScanPosition> position;
  std::optional<std::string_view> name;
  std::optional<std::string_view> comment;
  std::optional<DeviceTime> time;
  std::optional<ScanEvent> event;
};

/// Writes one framed LMDscandata telegram. @return its size.
Expected<std::size_t, EncodeError> encode_scan_data(const ScanDataSpec& spec, Encoding enc,
                                                    std::span<std::byte> out);

/// Upper bound of the frame size of a spec with `beams` values in each of `channels` channels
/// (names and comments up to 255 characters included).
constexpr std::size_t max_scan_frame_bytes(std::size_t beams, std::size_t channels, Encoding enc) {
  return enc == Encoding::kColaB ? 700 + channels * (32 + 2 * beams)
                                 : 900 + channels * (80 + 5 * beams);
}

}  // namespace safetrack::drivers::sick
