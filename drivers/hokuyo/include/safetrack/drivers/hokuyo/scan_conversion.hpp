#pragma once
// A parsed SCIP scan to the shared LidarScan (sensor frame, metres, host time), using the
// geometry the device reported in PP.
//
// Angles: step s points at (s - AFRT) * 2 pi / ARES, counter-clockwise seen from above, 0 rad
// straight ahead. UTM-30LX-EW / UST-10LX (ARES 1440, AMIN 0, AMAX 1080, AFRT 540): 1081 steps of
// 0.25 deg from -135 deg (step 0, on the right) to +135 deg (step 1080, on the left).
//
//                         y ^  +90 deg (step 900)
//                           |
//   step 1080 (+135 deg)    |
//                    \      |
//                     \   [ o ]----> x    0 deg: step AFRT (540)
//                     /
//   step 0 (-135 deg)          (the 90 deg behind the sensor are blind)
//
// A cluster of c steps becomes one value at the angle of the cluster's centre step.
// Ranges: a value below DMIN is an error code and becomes NaN; above DMAX, +inf (no return);
// otherwise millimetres / 1000.
#include <cstdint>
#include <span>

#include "safetrack/core/types.hpp"
#include "safetrack/drivers/hokuyo/scip_reply.hpp"
#include "safetrack/drivers/lidar_scan.hpp"

namespace safetrack::drivers::hokuyo {

/// Angle of device step `step` (may be fractional, for cluster centres) [rad].
double step_angle_rad(const SensorParameters& pp, double step);

struct ConversionCounters {
  std::uint32_t error_codes{0};  ///< values below DMIN (the device's error codes)
  std::uint32_t beyond_max{0};   ///< values above DMAX
};

/// Converts `reply` (with data) into `ranges_m` / `intensities` (at least as many elements as
/// the reply has values; intensities may be empty) and returns the LidarScan viewing them.
/// `stamp_ns` is the host time of the first value's step.
/// @note Never allocates.
LidarScan to_lidar_scan(const ScanReply& reply, const SensorParameters& pp, MonoTimeNs stamp_ns,
                        std::span<float> ranges_m, std::span<float> intensities,
                        ConversionCounters& counters);

}  // namespace safetrack::drivers::hokuyo
