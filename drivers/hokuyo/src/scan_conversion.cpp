#include "safetrack/drivers/hokuyo/scan_conversion.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

namespace safetrack::drivers::hokuyo {

double step_angle_rad(const SensorParameters& pp, double step) {
  return (step - static_cast<double>(pp.afrt)) * 2.0 * std::numbers::pi /
         static_cast<double>(pp.ares);
}

LidarScan to_lidar_scan(const ScanReply& reply, const SensorParameters& pp, MonoTimeNs stamp_ns,
                        std::span<float> ranges_m, std::span<float> intensities,
                        ConversionCounters& counters) {
  const ScanRequest& r = reply.echo.request;
  const std::size_t n = std::min(reply.ranges_mm.size(), ranges_m.size());
  const double cluster = r.cluster == 0 ? 1.0 : static_cast<double>(r.cluster);
  constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
  constexpr float kInf = std::numeric_limits<float>::infinity();
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint32_t v = reply.ranges_mm[i];
    if (v < pp.dmin_mm) {
      ranges_m[i] = kNaN;
      ++counters.error_codes;
    } else if (v > pp.dmax_mm) {
      ranges_m[i] = kInf;
      ++counters.beyond_max;
    } else {
      ranges_m[i] = static_cast<float>(v) * 0.001F;
    }
  }
  const std::size_t ni = std::min({reply.intensities.size(), intensities.size(), n});
  for (std::size_t i = 0; i < ni; ++i) intensities[i] = static_cast<float>(reply.intensities[i]);

  LidarScan scan;
  scan.stamp_ns = stamp_ns;
  scan.angle_min_rad =
      step_angle_rad(pp, static_cast<double>(r.start_step) + 0.5 * (cluster - 1.0));
  scan.angle_increment_rad = cluster * 2.0 * std::numbers::pi / static_cast<double>(pp.ares);
  scan.time_increment_s = cluster * pp.step_time_s();
  scan.ranges_m = ranges_m.first(n);
  scan.intensities = intensities.first(ni);
  return scan;
}

}  // namespace safetrack::drivers::hokuyo
