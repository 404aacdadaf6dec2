#pragma once
// Ground truth of a simulated scenario as the evaluation sees it: every object in the robot base
// frame of a given scenario time (world truth moved by the true robot pose at that time), its
// class, its footprint, and whether it is evaluated at all:
//
//  - objects whose truth point lies outside the evaluation region (a square of half side
//    region_half_m round the robot) are don't-care: the fusion grid ends at 8 m;
//  - objects that fewer than min_visible_hits beams of the robot's lidars hit (noise-free, central
//    ray) are don't-care: no sensor can see them (occluded, or in no field of view).
//
// Objects of which no part comes within region_half_m + dont_care_margin_m are left out entirely;
// an object whose truth point is out of the region but a part of which is within reach (the end
// of a long wall) is don't-care.
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "safetrack/drivers/sim/sim_lidar.hpp"
#include "safetrack/drivers/sim/sim_world.hpp"
#include "safetrack/eval/clear_mot.hpp"

namespace safetrack::eval {

struct TruthParams {
  double region_half_m{7.5};  ///< evaluated: truth point within |x|, |y| <= this (base frame) [m]
  double dont_care_margin_m{1.5};  ///< objects up to this beyond the region are don't-care [m]
  /// Beams that must hit an object for it to be evaluated; 0 evaluates hidden objects too.
  int min_visible_hits{2};
};

/// A lidar of the robot, as the visibility check needs it.
struct LidarSpec {
  sim::LidarMount mount;
  sim::SimLidarParams params;
};

class GroundTruth {
 public:
  /// @note Allocates; the evaluation is not on any hot path.
  GroundTruth(const sim::SimWorld& world, std::span<const LidarSpec> lidars,
              const TruthParams& params);

  /// The ground truth at scenario time t, in the base frame of that time.
  const std::vector<GtObject>& at(double t_s);

  std::uint64_t hidden_object_frames() const { return hidden_; }

 private:
  const sim::SimWorld& world_;
  TruthParams params_;
  std::vector<std::unique_ptr<sim::SimLidar>> lidars_;
  std::vector<GtObject> objects_;
  std::vector<sim::Shape> shapes_;
  std::vector<std::uint32_t> ids_;
  std::uint64_t hidden_{0};
};

}  // namespace safetrack::eval
