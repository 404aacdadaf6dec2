#pragma once
// Tracks and footprints for the prediction and safety decision tests.
#include <cmath>
#include <cstdint>
#include <vector>

#include "safetrack/core/clustering.hpp"
#include "safetrack/core/hypotheses.hpp"
#include "safetrack/core/prediction.hpp"
#include "safetrack/core/track.hpp"

namespace safetrack::test {

inline GridGeometry test_grid() {
  return GridGeometry{};
}  // 160 cells of 0.1 m, origin -8 m

/// A track with diagonal covariance: position sigma 5 cm, velocity sigma 0.1 m/s.
inline Track make_track(std::uint64_t id, double x, double y, double vx, double vy, bool moving,
                        double position_sigma = 0.05, double velocity_sigma = 0.1) {
  Track t;
  t.id = id;
  t.state = TrackState::kConfirmed;
  t.is_moving = moving;
  t.x_m = x;
  t.y_m = y;
  t.vx_mps = vx;
  t.vy_mps = vy;
  t.covariance.fill(0.0);
  t.covariance[0] = t.covariance[5] = position_sigma * position_sigma;
  t.covariance[10] = t.covariance[15] = velocity_sigma * velocity_sigma;
  return t;
}

/// Default prediction with room for a few small tracks.
inline PredictionParams few_tracks() {
  PredictionParams p;
  p.max_tracks = 8;
  p.max_shape_cells = 64;
  return p;
}

/// The grid cell that contains (x, y).
inline GridCell cell_at(double x, double y, const GridGeometry& g = test_grid()) {
  return {static_cast<std::int16_t>(std::floor((x - g.origin_m) / g.resolution_m)),
          static_cast<std::int16_t>(std::floor((y - g.origin_m) / g.resolution_m))};
}

}  // namespace safetrack::test
