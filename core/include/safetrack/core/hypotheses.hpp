#pragma once
// Measurement hypotheses of one cycle: every cluster, plus composite and split hypotheses built
// from the overlap of the clusters with the tracks' predicted shapes.
//
//   predicted shape of track t = its last cell list moved by its predicted displacement and the
//                                robot's motion (computed by the tracker)
//   o(t, c)   = cells of cluster c inside the predicted shape of t
//   composite: two or more clusters overlap "mostly" with the same track t (o'(t, c) is more than
//              composite_majority of all overlapping cells of c)  ->  one hypothesis, their union;
//              o' counts overlap with the predicted shape grown by composite_dilation_cells (0:
//              the shape itself), so that a foot swinging just past last cycle's shape counts
//   split:     one cluster c overlaps "largely" with two or more tracks (o(t, c) is at least
//              split_min_track_share of t's predicted cells; tracks that may split, i.e. not
//              tentative)  ->  one hypothesis per such track,
//              each cell of c going to the track whose predicted cells are nearest inside c
//              (breadth-first from the overlapping cells, 8-connected)
//
// Added hypotheses never replace the clusters: association decides which explain the tracks.
// Hypotheses [0, cluster count) are the clusters in Clustering order.
#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <span>
#include <vector>

#include "safetrack/core/clustering.hpp"
#include "safetrack/core/fusion_grid.hpp"
#include "safetrack/core/param_archive.hpp"

namespace safetrack {

/// Geometry of the robot-centred grid, as FusionGrid lays it out.
struct GridGeometry {
  int cells_per_side{160};
  double resolution_m{0.1};
  double origin_m{-8.0};  ///< coordinate of the outer edge of cell 0 [m]

  static GridGeometry of(const GridParams& p) {
    GridGeometry g;
    g.cells_per_side = static_cast<int>(std::ceil(p.size_m / p.resolution_m));
    g.resolution_m = p.resolution_m;
    g.origin_m = -0.5 * g.cells_per_side * p.resolution_m;
    return g;
  }
  std::size_t cell_count() const {
    return static_cast<std::size_t>(cells_per_side) * static_cast<std::size_t>(cells_per_side);
  }
  double center_x(int ix) const { return origin_m + (ix + 0.5) * resolution_m; }
  double center_y(int iy) const { return origin_m + (iy + 0.5) * resolution_m; }
  bool contains(int ix, int iy) const {
    return ix >= 0 && iy >= 0 && ix < cells_per_side && iy < cells_per_side;
  }
  std::size_t linear(GridCell c) const {
    return static_cast<std::size_t>(c.iy) * static_cast<std::size_t>(cells_per_side) +
           static_cast<std::size_t>(c.ix);
  }
  /// The cell containing (x, y); false outside the grid.
  bool cell_at(double x_m, double y_m, GridCell& out) const {
    const double fx = std::floor((x_m - origin_m) / resolution_m);
    const double fy = std::floor((y_m - origin_m) / resolution_m);
    if (!(fx >= 0.0 && fy >= 0.0 && fx < cells_per_side && fy < cells_per_side)) return false;
    out = GridCell{static_cast<std::int16_t>(fx), static_cast<std::int16_t>(fy)};
    return true;
  }
  /// Mean and covariance of the centres of `cells` (not empty) [m, m^2].
  void centroid_and_spread(std::span<const GridCell> cells, Eigen::Vector2d& mean,
                           Eigen::Matrix2d& spread) const {
    double sx = 0.0;
    double sy = 0.0;
    for (const GridCell& c : cells) {
      sx += center_x(c.ix);
      sy += center_y(c.iy);
    }
    const auto n = static_cast<double>(cells.size());
    mean = Eigen::Vector2d(sx / n, sy / n);
    double sxx = 0.0;
    double sxy = 0.0;
    double syy = 0.0;
    for (const GridCell& c : cells) {
      const double dx = center_x(c.ix) - mean.x();
      const double dy = center_y(c.iy) - mean.y();
      sxx += dx * dx;
      sxy += dx * dy;
      syy += dy * dy;
    }
    spread << sxx / n, sxy / n, sxy / n, syy / n;
  }
};

/// What a hypothesis or a track looks like to the sensors (the features of d_G and d_S).
struct ObjectFeatures {
  std::uint32_t cell_count{0};
  std::array<std::uint32_t, kMaxSensors> points_per_sensor{};
  std::uint32_t sensor_mask{0};  ///< bit i: sensor i saw it
  float min_z_m{0.0F};
  float max_z_m{0.0F};

  /// Adds the features of a disjoint cell set (the union of the two shapes).
  void merge(const ObjectFeatures& other) {
    if (cell_count == 0) {
      *this = other;
      return;
    }
    cell_count += other.cell_count;
    for (std::size_t s = 0; s < kMaxSensors; ++s)
      points_per_sensor[s] += other.points_per_sensor[s];
    sensor_mask |= other.sensor_mask;
    min_z_m = std::min(min_z_m, other.min_z_m);
    max_z_m = std::max(max_z_m, other.max_z_m);
  }
};

enum class HypothesisKind : std::uint8_t {
  kCluster = 0,    ///< one cluster as it is
  kComposite = 1,  ///< union of two or more clusters
  kSplit = 2,      ///< the part of one cluster nearest to one track
};

/// Most clusters one composite hypothesis can join.
inline constexpr std::size_t kMaxHypothesisMembers = 8;
/// Most parts one cluster can be split into (bounded by a 32-bit part mask).
inline constexpr std::size_t kMaxSplitParts = 16;

struct Hypothesis {
  HypothesisKind kind{HypothesisKind::kCluster};
  std::uint8_t member_count{0};     ///< clusters in `members`
  std::int8_t part{-1};             ///< split part index within its cluster; -1: whole clusters
  std::int32_t made_for_track{-1};  ///< composite/split: index of the track that prompted it
  std::array<std::uint32_t, kMaxHypothesisMembers> members{};  ///< cluster indices
  std::span<const GridCell> cells;                             ///< valid until the next generate()
  Eigen::Vector2d position{Eigen::Vector2d::Zero()};           ///< centroid of the cell centres [m]
  Eigen::Matrix2d spread{Eigen::Matrix2d::Zero()};  ///< covariance of the cell centres [m^2]
  ObjectFeatures features;
};

/// A track's predicted shape in the current grid.
struct TrackShape {
  std::span<const GridCell> cells;  ///< distinct cells
  bool may_split{true};  ///< whether a cluster may be split for this track (false: tentative)
  double x_m{0.0};  ///< predicted position, to break ties between two tracks claiming a cell [m]
  double y_m{0.0};
};

/// One (track, cluster) pair with overlapping cells.
struct ShapeOverlap {
  std::uint32_t track{0};
  std::uint32_t cluster{0};
  std::uint32_t cells{0};  ///< o(t, c)
};

struct HypothesisParams {
  bool composite_enabled{true};       ///< add composite hypotheses (off: baseline method)
  bool split_enabled{true};           ///< add split hypotheses (off: baseline method)
  int min_overlap_cells{1};           ///< fewer overlapping cells do not count as overlap [cells]
  int composite_dilation_cells{2};    ///< predicted shape grown by this for composites [cells]
  double composite_majority{0.5};     ///< share of a cluster's overlap one track must exceed [1]
  int composite_max_clusters{4};      ///< most clusters joined into one composite
  double split_min_track_share{0.4};  ///< share of a track's predicted cells a cluster covers [1]
  int split_max_parts{4};             ///< most tracks one cluster is split between
  int max_extra_hypotheses{4096};     ///< composite and split hypotheses per cycle; more: overflow

  template <typename Archive>
  void serialize(Archive& a) {
    a("composite_enabled", composite_enabled, kAny,
      "add composite hypotheses: clusters overlapping mostly with one track, joined");
    a("split_enabled", split_enabled, kAny,
      "add split hypotheses: a cluster overlapping largely with several tracks, divided");
    a("min_overlap_cells", min_overlap_cells, Bounds{1, 10000},
      "fewer overlapping cells between a cluster and a predicted track shape are no overlap "
      "[cells]");
    a("composite_dilation_cells", composite_dilation_cells, Bounds{0, 10},
      "for composite hypotheses, overlap is counted with the predicted track shape grown by this "
      "many cells (a foot swinging just past last cycle's shape); 0 = the shape itself [cells]");
    a("composite_majority", composite_majority, Bounds{0.0, 1.0, Bounds::kOpenMax},
      "a cluster belongs to a track's composite when more than this share of its overlapping "
      "cells overlap that track [1]");
    a("composite_max_clusters", composite_max_clusters,
      Bounds{2, static_cast<double>(kMaxHypothesisMembers)},
      "most clusters joined into one composite hypothesis (largest overlaps first)");
    a("split_min_track_share", split_min_track_share, Bounds{0.0, 1.0, Bounds::kOpenMin},
      "a cluster overlaps a track largely when it covers at least this share of the track's "
      "predicted cells [1]");
    a("split_max_parts", split_max_parts, Bounds{2, static_cast<double>(kMaxSplitParts)},
      "most tracks one cluster is split between (largest overlaps first)");
    a("max_extra_hypotheses", max_extra_hypotheses, Bounds{0, 65535},
      "most composite and split hypotheses per cycle; more are counted as overflow");
  }
};

struct HypothesisCounters {
  std::uint64_t composites{0};   ///< composite hypotheses added, since start
  std::uint64_t split_parts{0};  ///< split hypotheses added, since start
  std::uint64_t overflow{0};     ///< composite/split hypotheses dropped for max_extra_hypotheses
  std::uint64_t cluster_overflow{0};  ///< clusters beyond the max_clusters given at construction
  std::uint64_t overlap_overflow{0};  ///< grown-shape (track, cluster) pairs beyond capacity
};

class HypothesisGenerator {
 public:
  /// @note Allocates once, here, for at most `max_clusters` clusters and `max_tracks` tracks with
  ///       at most `max_track_cells` predicted cells in all; generate() never allocates.
  HypothesisGenerator(const HypothesisParams& params, const GridGeometry& geometry,
                      int max_clusters, int max_tracks, std::size_t max_track_cells);

  /// Builds this cycle's hypotheses. `tracks[i]` is the predicted shape of track i. With `grid`,
  /// split parts get their exact per-cell features; without, a part gets its cluster's point
  /// counts in proportion to its cells, and the cluster's heights.
  void generate(const Clustering& clustering, std::span<const TrackShape> tracks,
                const FusionGrid* grid = nullptr);

  std::span<const Hypothesis> hypotheses() const { return hypotheses_; }
  std::size_t cluster_count() const { return cluster_count_; }
  /// Every (track, cluster) pair with overlap this cycle, sorted by cluster, then track.
  std::span<const ShapeOverlap> overlaps() const { return exact_.pairs; }
  /// The same with the predicted shapes grown by composite_dilation_cells.
  std::span<const ShapeOverlap> grown_overlaps() const { return grown_.pairs; }
  const HypothesisCounters& counters() const { return counters_; }
  const HypothesisParams& params() const { return params_; }

 private:
  /// (track, cluster) overlap pairs sorted by cluster, with per-cluster totals and ranges.
  struct OverlapTable {
    std::vector<ShapeOverlap> pairs;
    std::vector<std::uint32_t> total;  ///< per cluster: sum of overlap over tracks
    std::vector<std::uint32_t> first;  ///< per cluster: first pair; first[c + 1]: end
    void reserve(std::size_t max_pairs, std::size_t clusters);
  };
  void count_overlaps(std::span<const TrackShape> tracks, int dilation, OverlapTable& table);
  void add_composites(const Clustering& clustering);
  void add_splits(const Clustering& clustering, std::span<const TrackShape> tracks,
                  const FusionGrid* grid);
  bool reserve_extra();
  void finish_geometry(Hypothesis& h) const;

  HypothesisParams params_;
  GridGeometry geometry_;
  std::size_t cluster_count_{0};
  std::vector<Hypothesis> hypotheses_;
  std::vector<GridCell> extra_cells_;     ///< cells of composite and split hypotheses
  std::vector<std::int32_t> cluster_of_;  ///< per grid cell: cluster index or -1
  std::vector<std::int32_t> part_of_;     ///< per grid cell: split part during one split, or -1
  std::vector<std::uint32_t> cell_mark_;  ///< per grid cell: dedup stamp of grown shapes
  std::uint32_t mark_{0};
  std::vector<std::int32_t> pair_of_cluster_;  ///< per cluster: overlap entry of the current track
  OverlapTable exact_;                         ///< o(t, c)
  OverlapTable grown_;                         ///< o'(t, c), composite_dilation_cells > 0 only
  std::vector<std::int32_t> majority_track_;   ///< per cluster: composite track or -1
  std::vector<std::uint32_t> order_;           ///< scratch: cluster or track indices
  std::vector<std::uint32_t> queue_;           ///< scratch: breadth-first queue (grid linear)
  std::vector<std::uint32_t> part_cells_;      ///< scratch: cells per split part
  HypothesisCounters counters_;
};

}  // namespace safetrack
