#include "safetrack/drivers/sick/scan_convert.hpp"

#include <cmath>
#include <limits>
#include <numbers>

namespace safetrack::drivers::sick {

AngleConvention angle_convention(SickFamily family, const AngleConvention& custom) {
  switch (family) {
    case SickFamily::kTim:
    case SickFamily::kLms1xx:
    case SickFamily::kLms5xx:
      return AngleConvention{-90.0, false};
    case SickFamily::kCustom:
      return custom;
  }
  return custom;
}

std::string_view to_string(ConvertError e) {
  switch (e) {
    case ConvertError::kNoDistanceChannel:
      return "no distance channel";
    case ConvertError::kBufferTooSmall:
      return "more beams than the scan buffers hold";
    case ConvertError::kBadGeometry:
      return "bad scan geometry";
  }
  return "?";
}

Expected<LidarScan, ConvertError> to_lidar_scan(const ScanData& scan,
                                                const AngleConvention& convention,
                                                MonoTimeNs stamp_ns, const ScanBuffers& buffers,
                                                int echo) {
  char dist_name[6] = {'D', 'I', 'S', 'T', static_cast<char>('0' + (echo % 10)), 0};
  const Channel* dist = scan.find(std::string_view(dist_name, 5));
  if (dist == nullptr) return Unexpected{ConvertError::kNoDistanceChannel};
  const std::size_t n = dist->count;
  if (n == 0 || dist->step_1e4deg == 0) return Unexpected{ConvertError::kBadGeometry};
  if (n > buffers.raw.size() || n > buffers.ranges_m.size()) {
    return Unexpected{ConvertError::kBufferTooSmall};
  }
  if (dist->decode(buffers.raw) != n) return Unexpected{ConvertError::kBadGeometry};
  const float k = dist->scale / 1000.0F;
  const float off = dist->offset;
  constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint16_t raw = buffers.raw[i];
    buffers.ranges_m[i] = raw < kMinValidRawDistance ? kNaN : static_cast<float>(raw) * k + off;
  }
  LidarScan out;
  out.stamp_ns = stamp_ns;
  out.ranges_m = buffers.ranges_m.first(n);

  char rssi_name[6] = {'R', 'S', 'S', 'I', static_cast<char>('0' + (echo % 10)), 0};
  const Channel* rssi = scan.find(std::string_view(rssi_name, 5));
  if (rssi != nullptr && rssi->count == n && buffers.intensities.size() >= n &&
      rssi->decode(buffers.raw) == n) {
    for (std::size_t i = 0; i < n; ++i) {
      buffers.intensities[i] = static_cast<float>(buffers.raw[i]) * rssi->scale + rssi->offset;
    }
    out.intensities = buffers.intensities.first(n);
  }

  constexpr double kRadPerDeg = std::numbers::pi / 180.0;
  const double start_deg = dist->start_angle_1e4deg * 1e-4;
  const double step_deg = dist->step_1e4deg * 1e-4;
  out.angle_min_rad = convention.to_sensor_deg(start_deg) * kRadPerDeg;
  out.angle_increment_rad = (convention.clockwise ? -step_deg : step_deg) * kRadPerDeg;
  const double f = scan.header.scan_frequency_hz();
  if (f > 0.0) {
    out.time_increment_s = step_deg / 360.0 / f;
  } else if (scan.header.measurement_frequency_100hz > 0) {
    out.time_increment_s = 1.0 / scan.header.measurement_frequency_hz();
  }
  return out;
}

}  // namespace safetrack::drivers::sick
