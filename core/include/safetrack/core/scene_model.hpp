#pragma once
// The static scene around the robot, for the per-track scene flags (track.hpp): which tracks
// belong to the long-lived static scene (static_background), which of them are parts of one
// structure (structure_id), and which are worth showing as possibly dynamic (dynamic_candidate).
// Subscribers use the flags to show what matters; the safety decision never reads them: every
// track stays an obstacle.
//
// Why a map and not the tracks: a wall the robot drives past is split into tracks that are born
// and die as parts of it come into view, are occluded and reappear; the tracks are short-lived,
// the wall is not. So the unit keeps a persistence map: for each cell, since when it has been
// occupied (a run of observations with gaps no longer than occupancy_gap_s: occlusion by a
// passer-by, beams missing a far wall) and when it was last seen occupied. The map is world-fixed:
// its axes are those of the odometry frame (the composition of every robot motion the tracker
// applied) and it follows the robot by whole-cell shifts (at most every map_recentre_m of
// travel), so a cell is never resampled and rounding never accumulates. Slow odometry drift moves
// a static object across cells slowly: every lookup accepts the 8 neighbours of a cell too, and a
// cell chain re-seen within occupancy_gap_s keeps its age.
//
// One update(), after the tracker's (tracks, footprints and the applied motion are this cycle's):
//   1. compose the motion into the odometry pose; an odometry reset (the motion is unknown)
//      forgets the map and every track's position history (the flags already set are kept)
//   2. stamp every occupied cell of the cycle (the clustering's cells) into the map; label the
//      objects: the connected components (gaps up to structure_gap_m) of the current cells
//      (seen within occupancy_gap_s) that hold a cell occupied now
//   3. per track (state kept by id, so it survives the tracker's management, births, deaths and
//      reordering): footprint extent along its principal axes; the share of its footprint on
//      long-lived cells (occupied for at least background_min_age_s); the position in the
//      odometry frame, kept at two anchors at most moved_window_s old
//      - has_moved (latched for the track's life): measured this cycle, compact (footprint length
//        <= person_max_extent_m: the centroid of a partially seen long object slides along it),
//        not sitting on the long-lived scene (a fragment sliding along an old wall), and
//        displaced by more than moved_distance_m from an anchor. Odometry drift within
//        moved_window_s (a few centimetres) and the centroid jitter of partial views of a
//        person-sized object (up to half its extent) stay below it.
//      - static_background (latched until the track moves): never moved, not moving now, and on
//        the long-lived scene: at least background_min_share of its footprint on long-lived
//        cells, or a long-lived part longer than person_max_extent_m (a wall track whose far end
//        has just come into view; no person is that long)
//      - dynamic_candidate: is_moving, or has_moved, or person-sized and not static_background.
//        Person-sized: footprint length in [person_min_extent_m, person_max_extent_m], width
//        <= person_max_extent_m, and the object its cells belong to no longer than
//        person_max_extent_m (a wall seen at a grazing angle is hit sparsely: tracks of a cell
//        or two along it; the object they form is the wall)
//   4. structures: the long-lived cells connected with gaps of at most structure_gap_m,
//      flooded from each background track's footprint in increasing id order; every background
//      track in one component gets the id of the oldest background track in it (ids increase
//      with age). A background track alone in its component carries its own id.
//
// Defaults, from what they must separate:
//   background_min_age_s 5 s: longer than the pause of a walking person (at a door, waiting for
//     the robot to pass: 1-3 s), so a pausing person stays a candidate; short enough that a
//     robot passing a wall at 0.5-1 m/s sees it long-lived while it is near (on the shared
//     recording, driven at about 0.7 m/s, the wall cells near a track held runs of 3-6 s). A
//     person who stands still longer becomes background: the price of having no classifier.
//   occupancy_gap_s 2 s: a passer-by (0.5 m wide, >= 0.25 m/s) hides a wall point for less; a
//     walker's trail is forgotten after it.
//   background_min_share 0.6: "mostly", with room for a wall track's newly seen end.
//   structure_gap_m 0.2 m: two empty cells (beam gaps on a far wall, the map's rotation
//     aliasing); narrower than a door or a person walking between furniture.
//   moved_distance_m 0.6 m in moved_window_s 2 s: above the centroid jitter of a partially seen
//     person-sized object (half of person_max_extent_m) plus odometry drift in the window (a
//     few centimetres: 3 % error turning gives 4 cm at 2.5 m in the test); the older anchor is
//     1-2 s old, so a walker at 0.3-0.6 m/s or faster reaches it.
//   person_min_extent_m 0.1 m: one leg (10-15 cm) is one or two cells at 0.1 m resolution.
//   person_max_extent_m 1.0 m: two legs mid-stride (a 0.7-0.8 m step plus the legs).
//
// Bounded: the map covers the grid at any heading (its side is the grid's diagonal plus the
// recentring margin), all buffers are allocated in the constructor; update() costs O(occupied
// cells + footprint cells * 9 + (labelled + flooded cells) * (2g+1)^2) with
// g = 1 + structure_gap_m / resolution,
// plus one O(map) shift at most every map_recentre_m of travel. No allocation per update.
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "safetrack/core/clustering.hpp"
#include "safetrack/core/hypotheses.hpp"
#include "safetrack/core/param_archive.hpp"
#include "safetrack/core/types.hpp"

namespace safetrack {

struct Track;

struct SceneParams {
  double background_min_age_s{5.0};  ///< a cell occupied this long is long-lived scene [s]
  double occupancy_gap_s{2.0};       ///< a cell unseen for longer starts a new run [s]
  double background_min_share{0.6};  ///< of a track's footprint on long-lived cells [1]
  double structure_gap_m{0.2};       ///< long-lived cells this far apart are one structure [m]
  double moved_distance_m{0.6};      ///< displacement that makes a track "has moved" [m]
  double moved_window_s{2.0};        ///< ... measured over at most this time [s]
  double person_min_extent_m{0.1};   ///< smallest footprint length of a person-sized track [m]
  double person_max_extent_m{1.0};   ///< largest footprint length and width of one [m]

  template <typename Archive>
  void serialize(Archive& a) {
    a("background_min_age_s", background_min_age_s, Bounds{0.0, 3600.0, Bounds::kOpenMin},
      "a grid cell occupied for this long (a run of observations, world-fixed by odometry) is "
      "part of the long-lived static scene; a track on such cells that never moved is "
      "static_background. A person standing still this long looks the same [s]");
    a("occupancy_gap_s", occupancy_gap_s, Bounds{0.0, 3600.0, Bounds::kOpenMin},
      "a cell not seen occupied for longer than this (occluded, out of view, or free) starts a "
      "new run of occupancy; shorter gaps (a passer-by occluding a wall) keep its age [s]");
    a("background_min_share", background_min_share, Bounds{0.0, 1.0, Bounds::kOpenMin},
      "share of a track's footprint cells that must be long-lived for static_background [1]");
    a("structure_gap_m", structure_gap_m, Bounds{0.0, 5.0},
      "long-lived cells separated by at most this much free space belong to one structure "
      "(structure_id) [m]");
    a("moved_distance_m", moved_distance_m, Bounds{0.0, 100.0, Bounds::kOpenMin},
      "a compact track (footprint length <= person_max_extent_m) off the long-lived scene that "
      "is displaced this far (odometry frame) within moved_window_s has moved: "
      "dynamic_candidate for the rest of its life, never static_background [m]");
    a("moved_window_s", moved_window_s, Bounds{0.0, 60.0, Bounds::kOpenMin},
      "the displacement of moved_distance_m is measured over at most this time, so that "
      "odometry drift on a static object stays far below it [s]");
    a("person_min_extent_m", person_min_extent_m, Bounds{0.0, 10.0},
      "smallest footprint length (principal axis, cells included) of a person-sized track: "
      "one leg [m]");
    a("person_max_extent_m", person_max_extent_m, Bounds{0.0, 10.0, Bounds::kOpenMin},
      "largest footprint length and width of a person-sized track: two legs mid-stride [m]");
  }
};

struct SceneCounters {
  std::uint64_t map_shifts{0};  ///< times the map followed the robot
  std::uint64_t map_resets{0};  ///< odometry resets that forgot the map
  std::uint64_t structures{0};  ///< structures found in the last update
  std::uint64_t background{0};  ///< static_background tracks in the last update
  std::uint64_t candidates{0};  ///< dynamic_candidate tracks in the last update
  std::uint64_t overflow{0};    ///< tracks beyond max_tracks left unflagged
};

class SceneModel {
 public:
  /// `geometry`: the fusion grid's cells (footprints and occupied cells are in it);
  /// `max_tracks`: the most tracks an update sees.
  /// @note Allocates everything here; update() never allocates.
  SceneModel(const SceneParams& params, const GridGeometry& geometry, int max_tracks);

  /// Sets the scene flags of `tracks` (this cycle's, in the current base frame). `shape_cells`
  /// holds their footprints (Track::footprint_first/count index it); `occupied` is every
  /// occupied cell of the cycle; `T_prev_curr` the robot motion the tracker applied (the
  /// current base frame in the previous one); `odometry_reset`: that motion was unknown.
  void update(std::span<Track> tracks, std::span<const GridCell> shape_cells,
              std::span<const GridCell> occupied, MonoTimeNs stamp_ns, const Pose2D& T_prev_curr,
              bool odometry_reset);

  const SceneCounters& counters() const { return counters_; }
  const SceneParams& params() const { return params_; }
  /// How long the cell under base-frame point (x, y) has been occupied (its 8 neighbours
  /// included) as of the last update; 0 if free or unknown [s]. For tests and diagnostics.
  double occupied_for_s(double x_m, double y_m) const;
  /// Whether the track with this id has moved (as of the last update; false if unknown).
  bool has_moved(std::uint64_t track_id) const;

  /// The map follows the robot by whole cells once it is this far from the map's centre [m].
  static constexpr double kRecentreM = 1.0;

 private:
  struct Cell {
    MonoTimeNs since_ns{0};  ///< start of the current run of occupancy
    MonoTimeNs last_ns{0};   ///< last time seen occupied; 0: never
  };
  struct TrackMemory {
    std::uint64_t id{0};
    std::array<Eigen::Vector2d, 2> anchor{};  ///< odometry frame [m]; [0] the older
    std::array<MonoTimeNs, 2> anchor_ns{};
    std::uint32_t anchors{0};
    bool has_moved{false};
    bool background{false};
  };

  /// Map cell of a base-frame grid cell, or -1 outside the map.
  std::int32_t map_cell_of(GridCell c) const;
  std::int32_t map_cell_of_point(double x_m, double y_m) const;
  /// Seen occupied within occupancy_gap_s, after the last odometry reset.
  bool current(const Cell& cell) const;
  /// Length of the cell's current run of occupancy, -1 if not current [ns].
  MonoTimeNs run_length(std::int32_t m) const;
  /// The longest run of m and its 8 neighbours (slow drift, rotation aliasing) [ns].
  MonoTimeNs longest_run_near(std::int32_t m) const;
  bool long_lived(std::int32_t m) const;
  bool long_lived_near(std::int32_t m) const;
  void follow_robot();
  const TrackMemory* previous_memory(std::uint64_t id) const;
  /// Connected components of the current cells (gaps up to structure_gap_m) that hold a cell
  /// occupied this update: the objects.
  void label_objects(std::span<const GridCell> occupied);
  /// Length along its principal axis of the longest object the footprint's cells belong to [m].
  double object_length_m(std::span<const GridCell> footprint) const;
  void update_structures(std::span<Track> tracks, std::span<const GridCell> shape_cells);

  SceneParams params_;
  GridGeometry geometry_;
  int side_{0};  ///< map cells per side
  MonoTimeNs min_age_ns_{0};
  MonoTimeNs gap_ns_{0};
  MonoTimeNs window_ns_{0};
  int structure_reach_{1};  ///< cells: neighbours within this Chebyshev distance connect
  std::vector<Cell> map_;
  std::vector<Cell> shifted_;                        ///< scratch of the same size for a shift
  Eigen::Vector2d origin_{Eigen::Vector2d::Zero()};  ///< odometry frame: corner of map cell (0,0)
  Pose2D T_odom_curr_;
  double cos_yaw_{1.0};  ///< of T_odom_curr_.yaw_rad
  double sin_yaw_{0.0};
  MonoTimeNs now_ns_{0};
  MonoTimeNs forget_before_ns_{0};        ///< cells last seen before this are unknown (reset)
  std::vector<TrackMemory> memory_;       ///< last update's, in its tracks' order
  std::vector<TrackMemory> next_memory_;  ///< being written
  struct IdIndex {
    std::uint64_t id;
    std::uint32_t index;  ///< into memory_
  };
  std::vector<IdIndex> by_id_;             ///< memory_ sorted by id, for the lookup
  std::vector<std::uint32_t> order_;       ///< background tracks by increasing id
  std::vector<std::uint32_t> label_mark_;  ///< per map cell: update that labelled it
  std::vector<std::uint64_t> label_;       ///< per map cell: structure id
  struct ObjectMoments {
    double n{0.0}, sx{0.0}, sy{0.0}, sxx{0.0}, sxy{0.0}, syy{0.0};  ///< map cell units
  };
  std::vector<std::uint32_t> object_mark_of_;  ///< per map cell: update that labelled it
  std::vector<std::uint32_t> object_of_;       ///< per map cell: index into objects_
  std::vector<ObjectMoments> objects_;
  std::uint32_t object_mark_{0};
  std::vector<std::int32_t> queue_;
  std::vector<GridCell> long_lived_cells_;  ///< of one footprint
  std::uint32_t mark_{0};
  SceneCounters counters_;
};

}  // namespace safetrack
