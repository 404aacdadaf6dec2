#pragma once
// Association of hypotheses to tracks by feature distance, greedy and exclusive.
//
//   d(h, o) = d_G + d_S
//   d_G = (z_h - p_o)^T S^-1 (z_h - p_o)  +  w_cells |N_h - N_o| / max(N_h, N_o)
//         S = P_pp(o) + R(h): position block of the innovation covariance; N: occupied cells
//   d_S = mean over the sensors k that saw both h and o of
//         d_k = w_points |n_k(h) - n_k(o)| / max(n_k(h), n_k(o))
//             + [k measures heights] w_height (|max_z(h) - max_z(o)| + |min_z(h) - min_z(o)|)
//         or the constant d_P when no sensor saw both
//
// Candidate pairs: for each track, the hypotheses whose position lies within
//   r = min(max_neighbourhood_m, neighbourhood_m + extent(o) + sqrt(gate) sqrt(lambda_max(P_pp)))
// of its predicted position (a 2D k-d tree over the hypothesis positions), and then within the
// Mahalanobis gate. Pairs are taken greedily by ascending d. Taking h for o takes o, and takes
// the cells of h: every other hypothesis sharing a cell with h (the cluster itself, every
// composite containing one of its clusters, the split parts of its clusters; for a split part:
// its whole cluster and the composites containing it, not the other parts) becomes unavailable,
// so each cluster cell feeds at most one track.
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "safetrack/core/hypotheses.hpp"
#include "safetrack/core/param_archive.hpp"

namespace safetrack {

struct AssociationParams {
  double neighbourhood_m{0.5};       ///< search radius around a track beyond extent and gate [m]
  double max_neighbourhood_m{3.0};   ///< largest search radius [m]
  double gate_mahalanobis_sq{16.0};  ///< largest squared Mahalanobis distance of a pair [1]
  double cell_count_weight{2.0};     ///< w_cells: weight of the relative cell count difference
  double point_count_weight{1.0};    ///< w_points: weight of the relative point count difference
  double height_weight_per_m{1.0};   ///< w_height: weight of height differences [1/m]
  double no_common_sensor_penalty{1.0};  ///< d_P: d_S when no sensor saw both [1]
  int max_candidates{65536};             ///< candidate pairs per cycle; more are overflow

  template <typename Archive>
  void serialize(Archive& a) {
    a("neighbourhood_m", neighbourhood_m, Bounds{0.0, 10.0},
      "k-d tree search radius around a track's predicted position, beyond its extent and its "
      "gate [m]");
    a("max_neighbourhood_m", max_neighbourhood_m, Bounds{0.0, 50.0, Bounds::kOpenMin},
      "largest k-d tree search radius around a track [m]");
    a("gate_mahalanobis_sq", gate_mahalanobis_sq, Bounds{0.0, 1000.0, Bounds::kOpenMin},
      "largest squared Mahalanobis distance of a hypothesis to a track's predicted position "
      "(2 degrees of freedom: 9.2 = 99 %, 13.8 = 99.9 %) [1]");
    a("cell_count_weight", cell_count_weight, Bounds{0.0, 100.0},
      "weight of the relative difference in occupied cells in d_G [1]");
    a("point_count_weight", point_count_weight, Bounds{0.0, 100.0},
      "weight of the relative difference in points of one sensor in d_k [1]");
    a("height_weight_per_m", height_weight_per_m, Bounds{0.0, 100.0},
      "weight of the difference in lowest and highest point, for sensors that measure heights, "
      "in d_k [1/m]");
    a("no_common_sensor_penalty", no_common_sensor_penalty, Bounds{0.0, 100.0},
      "d_S when no sensor saw both the hypothesis and the track (d_P) [1]");
    a("max_candidates", max_candidates, Bounds{1, 10000000},
      "most candidate pairs per cycle; more are counted as overflow");
  }
};

/// What association needs of one track, predicted into the current frame.
struct TrackPrediction {
  Eigen::Vector2d position{Eigen::Vector2d::Zero()};    ///< predicted position [m]
  Eigen::Matrix2d covariance{Eigen::Matrix2d::Zero()};  ///< its covariance P_pp [m^2]
  ObjectFeatures features;                              ///< as last measured
  double extent_m{0.0};  ///< largest distance of a predicted cell from the position [m]
};

/// The terms of d(h, o), for tests and diagnostics.
struct DistanceTerms {
  double mahalanobis_sq{0.0};
  double cell_term{0.0};
  double geometric{0.0};  ///< d_G
  double sensor{0.0};     ///< d_S (d_P when no common sensor)
  bool common_sensor{false};
  double total() const { return geometric + sensor; }
};

/// d_k of one sensor.
double sensor_feature_distance(const ObjectFeatures& h, const ObjectFeatures& o, std::size_t sensor,
                               bool measures_height, const AssociationParams& p);
/// d_S, or d_P when no sensor saw both. Bit k of `height_sensor_mask`: sensor k measures heights.
double sensor_distance(const ObjectFeatures& h, const ObjectFeatures& o,
                       std::uint32_t height_sensor_mask, const AssociationParams& p,
                       bool* common_sensor = nullptr);
/// All terms of d(h, o) for a hypothesis at `z` with measurement noise `R`.
DistanceTerms association_distance(const Eigen::Vector2d& z, const Eigen::Matrix2d& R,
                                   const ObjectFeatures& h, const TrackPrediction& o,
                                   std::uint32_t height_sensor_mask, const AssociationParams& p);

/// A static 2D k-d tree over a point set that is rebuilt every cycle.
///
/// nanoflann's KDTreeSingleIndexAdaptor frees and re-mallocs its node pool on every
/// buildIndex() (PooledAllocator::free_all + ::malloc), i.e. heap traffic every cycle; this tree
/// is an implicit balanced tree over a preallocated index array (median splits with
/// std::nth_element, split axis = the longer side of the range's bounding box), so build() and
/// radius_search() never allocate. Its results equal nanoflann's and brute force (tested).
class PointIndex2D {
 public:
  /// @note Allocates once, here, for at most `max_points` points.
  explicit PointIndex2D(std::size_t max_points, std::size_t leaf_size = 8);

  /// Indexes `points` (copied). @return false, with an empty index, beyond max_points.
  bool build(std::span<const Eigen::Vector2d> points);
  std::size_t size() const { return index_.size(); }

  /// Calls visit(i) for every point i with |p_i - (x, y)| <= radius, in no particular order.
  template <typename Visit>
  void radius_search(double x, double y, double radius, Visit&& visit) const;

 private:
  struct Range {
    std::uint32_t lo;
    std::uint32_t hi;
  };
  static constexpr std::size_t kMaxDepth = 64;

  std::size_t leaf_size_;
  std::vector<double> xy_;            ///< x0, y0, x1, y1, ...
  std::vector<std::uint32_t> index_;  ///< permutation of the points, the tree order
  std::vector<std::uint8_t> axis_;    ///< per median position of an inner range: split axis
  std::vector<Range> build_stack_;
};

template <typename Visit>
void PointIndex2D::radius_search(double x, double y, double radius, Visit&& visit) const {
  if (index_.empty() || !(radius >= 0.0)) return;
  const double r2 = radius * radius;
  std::array<Range, kMaxDepth> stack{};
  std::size_t top = 0;
  stack[top++] = Range{0, static_cast<std::uint32_t>(index_.size())};
  auto test = [&](std::uint32_t i) {
    const double dx = xy_[2 * i] - x;
    const double dy = xy_[2 * i + 1] - y;
    if (dx * dx + dy * dy <= r2) visit(i);
  };
  while (top > 0) {
    const Range r = stack[--top];
    if (r.hi - r.lo <= leaf_size_) {
      for (std::uint32_t k = r.lo; k < r.hi; ++k) test(index_[k]);
      continue;
    }
    const std::uint32_t mid = r.lo + (r.hi - r.lo) / 2;
    const std::uint32_t m = index_[mid];
    test(m);
    const double q = axis_[mid] == 0 ? x : y;
    const double split = xy_[2 * m + axis_[mid]];
    // Left holds coordinates <= split, right >= split.
    if (q - radius <= split && top < kMaxDepth) stack[top++] = Range{r.lo, mid};
    if (q + radius >= split && top < kMaxDepth) stack[top++] = Range{mid + 1, r.hi};
  }
}

struct AssociationCandidate {
  double distance{0.0};
  std::uint32_t hypothesis{0};
  std::uint32_t track{0};
};

struct AssociationCounters {
  std::uint64_t candidate_overflow{0};  ///< pairs dropped for max_candidates, since start
  std::uint64_t index_overflow{0};      ///< cycles with more hypotheses than the index holds
};

class Associator {
 public:
  /// @note Allocates once, here; associate() never allocates.
  Associator(const AssociationParams& params, int max_hypotheses, int max_tracks, int max_clusters);

  /// One cycle. `measurement_cov[i]` is R of hypothesis i; `cluster_count` the number of
  /// clusters the hypotheses are built from; bit k of `height_sensor_mask`: sensor k measures
  /// heights.
  void associate(std::span<const Hypothesis> hypotheses,
                 std::span<const Eigen::Matrix2d> measurement_cov, std::size_t cluster_count,
                 std::span<const TrackPrediction> tracks, std::uint32_t height_sensor_mask);

  /// Candidate pairs of the last cycle, ascending distance.
  std::span<const AssociationCandidate> candidates() const { return candidates_; }
  /// Pairs taken in the last cycle, in the order they were taken.
  std::span<const AssociationCandidate> assignments() const { return assignments_; }
  /// Hypothesis taken by track t in the last cycle, or -1.
  std::int32_t hypothesis_of_track(std::size_t t) const { return track_hypothesis_[t]; }
  /// Whether hypothesis i shares no cell with a taken hypothesis (taken ones are unavailable).
  bool available(const Hypothesis& h) const;
  /// Whether any cell of cluster c was taken.
  bool cluster_used(std::size_t c) const { return whole_used_[c] != 0 || parts_used_[c] != 0; }
  const AssociationCounters& counters() const { return counters_; }
  const AssociationParams& params() const { return params_; }

 private:
  void take(const Hypothesis& h);

  AssociationParams params_;
  PointIndex2D index_;
  std::vector<Eigen::Vector2d> positions_;
  std::vector<AssociationCandidate> candidates_;
  std::vector<AssociationCandidate> assignments_;
  std::vector<std::int32_t> track_hypothesis_;
  std::vector<std::uint8_t> whole_used_;   ///< per cluster: taken as a whole (or in a composite)
  std::vector<std::uint32_t> parts_used_;  ///< per cluster: bit p: split part p taken
  AssociationCounters counters_;
};

}  // namespace safetrack
