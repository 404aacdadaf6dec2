#pragma once
// A planar scan as a lidar reports it once its protocol is decoded, and the preprocessing every
// planar lidar shares before its points enter a ring: invalid and out-of-range rays, angular
// masks, rays that hit the robot itself (footprint polygon) and veiling/shadow points at depth
// discontinuities are removed and counted apart; the rest are moved into the base frame.
//
// The protocol drivers (drivers/sick, drivers/hokuyo) produce LidarScan; LidarPreprocessor is
// implemented in drivers/common/src/lidar_preprocess.cpp.
//
// Removal order (each ray is counted once, under the first reason that applies):
//   invalid -> out_of_range -> masked -> self_hits -> shadows -> kept (or dropped_full)
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "safetrack/core/param_archive.hpp"
#include "safetrack/core/types.hpp"

namespace safetrack::drivers {

/// Pose of a sensor in the robot base frame.
struct SensorMount {
  double x_m{0.0};
  double y_m{0.0};
  double z_m{0.2};
  double yaw_rad{0.0};
};

/// One scan in the sensor's own frame: beam i points at angle_min + i * angle_increment,
/// counter-clockwise from the sensor's forward axis (a driver converts the device's convention).
struct LidarScan {
  MonoTimeNs stamp_ns{0};           ///< host monotonic time of beam 0
  double angle_min_rad{0.0};        ///< angle of beam 0 [rad]
  double angle_increment_rad{0.0};  ///< angle between beams [rad]; negative for clockwise devices
  double time_increment_s{0.0};     ///< time between beams [s]
  std::span<const float> ranges_m;  ///< NaN, 0 or +inf: no valid return
  std::span<const float> intensities;  ///< empty when the device sends none
};

/// An angular sector [begin, end) of the sensor frame whose rays are always removed [deg].
/// Angles are counter-clockwise from the sensor's forward axis; a sector may extend past
/// +-180 deg (e.g. 170..190 removes the rear): rays are compared modulo 360 deg.
struct AngleMask {
  double begin_deg{0.0};
  double end_deg{0.0};

  template <typename Archive>
  void serialize(Archive& a) {
    a("begin_deg", begin_deg, Bounds{-360.0, 360.0},
      "start of the removed sector, sensor frame, counter-clockwise from forward [deg]");
    a("end_deg", end_deg, Bounds{-360.0, 360.0},
      "end of the removed sector; above begin_deg [deg]");
  }
};

/// A point of the robot's footprint polygon in the base frame [m].
struct FootprintPoint {
  double x_m{0.0};
  double y_m{0.0};

  template <typename Archive>
  void serialize(Archive& a) {
    a("x_m", x_m, Bounds{-20.0, 20.0}, "footprint vertex in the base frame, forward [m]");
    a("y_m", y_m, Bounds{-20.0, 20.0}, "footprint vertex in the base frame, left [m]");
  }
};

struct LidarPreprocessParams {
  double min_range_m{0.05};  ///< shorter returns are invalid [m]
  double max_range_m{30.0};  ///< longer returns are invalid [m]
  /// Veiling-point filter: a point whose line to its neighbour makes an angle below this with
  /// the beam is a mixed pixel at a depth edge [deg]; 0 disables the filter.
  double shadow_angle_deg{8.0};
  std::vector<AngleMask> masks;           ///< sectors removed (e.g. a mast in view)
  std::vector<FootprintPoint> footprint;  ///< polygon; points inside are the robot itself
  double footprint_padding_m{0.02};       ///< the polygon grown by this [m]

  template <typename Archive>
  void serialize(Archive& a) {
    a("min_range_m", min_range_m, Bounds{0.0, 100.0}, "shorter returns are invalid [m]");
    a("max_range_m", max_range_m, Bounds{0.0, 1000.0, Bounds::kOpenMin},
      "longer returns are invalid [m]");
    a("shadow_angle_deg", shadow_angle_deg, Bounds{0.0, 45.0},
      "veiling-point filter angle at depth edges; 0 disables it [deg]");
    a("footprint_padding_m", footprint_padding_m, Bounds{0.0, 1.0},
      "the footprint polygon is grown by this before removing self-hits [m]");
    a.list("masks", masks, {}, "angular sectors of the sensor frame whose rays are removed");
    a.list("footprint", footprint, {},
           "robot footprint polygon in the base frame (3 or more vertices, or empty = none); "
           "rays ending inside it are self-hits");
  }
};

/// What preprocessing removed from one scan, by reason.
struct PreprocessCounters {
  std::uint32_t kept{0};
  std::uint32_t invalid{0};  ///< NaN, 0, inf: no return
  std::uint32_t out_of_range{0};
  std::uint32_t masked{0};
  std::uint32_t self_hits{0};     ///< inside the robot's footprint
  std::uint32_t shadows{0};       ///< veiling points at depth discontinuities
  std::uint32_t dropped_full{0};  ///< kept but no room left in `out` (the batch is truncated)
};

class LidarPreprocessor {
 public:
  /// @note Allocates here (polygon copies); run() never allocates.
  LidarPreprocessor(const LidarPreprocessParams& params, const SensorMount& mount);

  /// Writes the kept points (base frame, z = mount height) into `out`, at most out.size().
  /// `counters` is reset first. `intensities` are not used for filtering.
  /// @return the number of points written; `counters` says what was removed and why.
  std::size_t run(const LidarScan& scan, std::span<ObstaclePoint> out,
                  PreprocessCounters& counters) const;

  const LidarPreprocessParams& params() const { return params_; }
  const SensorMount& mount() const { return mount_; }

 private:
  bool in_footprint(double x, double y) const;

  LidarPreprocessParams params_;
  SensorMount mount_;
  // Footprint bounding box grown by the padding: a cheap reject before the polygon test.
  double fp_min_x_{0.0}, fp_max_x_{0.0}, fp_min_y_{0.0}, fp_max_y_{0.0};
  double shadow_tan_{0.0};  ///< tan(shadow_angle), 0 = filter off
};

}  // namespace safetrack::drivers
