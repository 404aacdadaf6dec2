#pragma once
// What safetrack reports about one obstacle. State and covariance are in the robot base frame of
// the cycle's stamp: (x, y, vx, vy), metres and metres per second.
#include <array>
#include <cstdint>

#include "safetrack/core/types.hpp"

namespace safetrack {

enum class TrackState : std::uint8_t {
  kTentative = 0,  ///< seen, not yet often enough to report as certain
  kConfirmed = 1,  ///< seen in enough consecutive cycles
  kCoasting = 2,   ///< not seen this cycle; position predicted
};

struct Track {
  std::uint64_t id{0};  ///< unique over the daemon's life, never reused
  TrackState state{TrackState::kTentative};
  bool is_moving{false};
  double x_m{0.0};
  double y_m{0.0};
  double vx_mps{0.0};
  double vy_mps{0.0};
  std::array<double, 16> covariance{};  ///< of (x, y, vx, vy), row-major [m^2, m^2/s, m^2/s^2]
  float min_z_m{0.0F};
  float max_z_m{0.0F};
  std::uint32_t sensor_mask{0};  ///< bit i: configured sensor i contributed this cycle
  MonoTimeNs first_seen_ns{0};
  MonoTimeNs last_seen_ns{0};
  std::uint32_t hits{0};             ///< consecutive cycles with a measurement
  std::uint32_t misses{0};           ///< consecutive cycles without
  std::uint32_t footprint_first{0};  ///< into the tracker's footprint cells, this cycle only
  std::uint32_t footprint_count{0};
  bool velocity_converged{false};  ///< velocity standard deviation below the tracker's bound
  std::uint8_t measured_by{0};     ///< this cycle: 0 not measured, 1 cluster, 2 composite, 3 split
  /// Scene flags for subscribers (what to show), set by the SceneModel (scene_model.hpp); the
  /// safety decision ignores them and treats every track as an obstacle. Part of the long-lived
  /// static scene (a wall, furniture): never moved, on cells occupied world-fixed for at least
  /// scene.background_min_age_s. Kept until the track moves.
  bool static_background{false};
  /// Is moving, or has moved (for the track's life), or is person-sized (the track and the
  /// object its cells form) and not static_background (no learned person classifier).
  bool dynamic_candidate{false};
  /// Non-zero exactly when static_background: the background tracks of one static structure
  /// (a wall seen as several tracks, connected through long-lived cells) carry the same id, that
  /// of its oldest track (a lone one its own).
  std::uint64_t structure_id{0};
};

}  // namespace safetrack
