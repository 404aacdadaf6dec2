#pragma once
// From a decoded LMDscandata telegram to a LidarScan in the sensor frame.
//
// Angle convention. SICK reports angles in its own device frame, whose zero and direction differ
// by family. safetrack's sensor frame is x forward, y left, angles counter-clockwise from x:
//
//      sensor_angle = zero_offset_deg + (clockwise ? -device_angle : +device_angle)
//
//   family   device 0 deg   forward at   direction           zero_offset_deg  clockwise
//   tim      right          90 deg       counter-clockwise   -90              false
//   lms1xx   right          90 deg       counter-clockwise   -90              false
//   lms5xx   right          90 deg       counter-clockwise   -90              false
//   custom   from the config (zero_offset_deg, clockwise)
//
// e.g. a TiM's 270 deg scan from -45 to 225 deg (device) becomes -135 to +135 deg (sensor).
// The sensor's pose on the robot (mount yaw) is a separate, explicit setting (SensorMount).
//
// Ranges: metres = raw * scale / 1000 + offset (the scale factor is applied: some TiM models
// send 2.0). Raw values below 16 are status codes, not distances (0: no echo, 1: dazzled,
// others reserved), and become NaN (invalid, counted by preprocessing).
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

#include "safetrack/core/expected.hpp"
#include "safetrack/drivers/lidar_scan.hpp"
#include "safetrack/drivers/sick/scan_data.hpp"
#include "safetrack/drivers/sick/sick_params.hpp"

namespace safetrack::drivers::sick {

struct AngleConvention {
  double zero_offset_deg{-90.0};
  bool clockwise{false};

  double to_sensor_deg(double device_deg) const {
    return zero_offset_deg + (clockwise ? -device_deg : device_deg);
  }
  double to_device_deg(double sensor_deg) const {
    return clockwise ? zero_offset_deg - sensor_deg : sensor_deg - zero_offset_deg;
  }
};

/// The convention of a family; for kCustom returns `custom`.
AngleConvention angle_convention(SickFamily family, const AngleConvention& custom = {});

/// Raw distance values below this are status codes (no echo, dazzled, reserved).
inline constexpr std::uint16_t kMinValidRawDistance = 16;

enum class ConvertError : std::uint8_t {
  kNoDistanceChannel,  ///< no DIST<echo> channel in the telegram
  kBufferTooSmall,     ///< more beams than the scan buffers hold
  kBadGeometry,        ///< zero angular step or an empty channel
};
std::string_view to_string(ConvertError e);

/// Caller-owned buffers the LidarScan's spans point into (sized once, at configure time).
struct ScanBuffers {
  std::span<std::uint16_t> raw;  ///< scratch for decoding, >= beams
  std::span<float> ranges_m;     ///< >= beams
  std::span<float> intensities;  ///< >= beams, or empty to skip intensities
};

/// Converts the DIST<echo> channel (and RSSI<echo> if present with the same count) to a
/// LidarScan stamped `stamp_ns`. time_increment = step / 360 deg / scan frequency.
Expected<LidarScan, ConvertError> to_lidar_scan(const ScanData& scan,
                                                const AngleConvention& convention,
                                                MonoTimeNs stamp_ns, const ScanBuffers& buffers,
                                                int echo = 1);

}  // namespace safetrack::drivers::sick
