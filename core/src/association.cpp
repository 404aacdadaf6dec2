#include "safetrack/core/association.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "safetrack/core/kalman_cv.hpp"

namespace safetrack {
namespace {

double relative_difference(double a, double b) {
  const double m = std::max(a, b);
  return m > 0.0 ? std::abs(a - b) / m : 0.0;
}

}  // namespace

double sensor_feature_distance(const ObjectFeatures& h, const ObjectFeatures& o, std::size_t sensor,
                               bool measures_height, const AssociationParams& p) {
  double d = p.point_count_weight *
             relative_difference(h.points_per_sensor[sensor], o.points_per_sensor[sensor]);
  if (measures_height) {
    d += p.height_weight_per_m * (std::abs(static_cast<double>(h.max_z_m) - o.max_z_m) +
                                  std::abs(static_cast<double>(h.min_z_m) - o.min_z_m));
  }
  return d;
}

double sensor_distance(const ObjectFeatures& h, const ObjectFeatures& o,
                       std::uint32_t height_sensor_mask, const AssociationParams& p,
                       bool* common_sensor) {
  const std::uint32_t common = h.sensor_mask & o.sensor_mask;
  if (common_sensor != nullptr) *common_sensor = common != 0;
  if (common == 0) return p.no_common_sensor_penalty;
  double sum = 0.0;
  int n = 0;
  for (std::size_t k = 0; k < kMaxSensors; ++k) {
    if ((common & (1U << k)) == 0) continue;
    sum += sensor_feature_distance(h, o, k, (height_sensor_mask & (1U << k)) != 0, p);
    ++n;
  }
  return sum / n;
}

namespace {

/// Squared Mahalanobis distance of z to the track's predicted position with S = P_pp + R (2x2
/// inverse in closed form); +inf when S is not positive definite.
double mahalanobis_sq(const Eigen::Vector2d& z, const Eigen::Matrix2d& R,
                      const TrackPrediction& o) {
  const double a = o.covariance(0, 0) + R(0, 0);
  const double b = 0.5 * (o.covariance(0, 1) + o.covariance(1, 0) + R(0, 1) + R(1, 0));
  const double c = o.covariance(1, 1) + R(1, 1);
  const double det = a * c - b * b;
  if (!std::isfinite(det) || !(det > 0.0) || !(a > 0.0)) {
    return std::numeric_limits<double>::infinity();
  }
  const double dx = z.x() - o.position.x();
  const double dy = z.y() - o.position.y();
  return (c * dx * dx - 2.0 * b * dx * dy + a * dy * dy) / det;
}

}  // namespace

DistanceTerms association_distance(const Eigen::Vector2d& z, const Eigen::Matrix2d& R,
                                   const ObjectFeatures& h, const TrackPrediction& o,
                                   std::uint32_t height_sensor_mask, const AssociationParams& p) {
  DistanceTerms d;
  d.mahalanobis_sq = mahalanobis_sq(z, R, o);
  d.cell_term = p.cell_count_weight * relative_difference(h.cell_count, o.features.cell_count);
  d.geometric = d.mahalanobis_sq + d.cell_term;
  d.sensor = sensor_distance(h, o.features, height_sensor_mask, p, &d.common_sensor);
  return d;
}

// ---------------------------------------------------------------------------------------------
// PointIndex2D

PointIndex2D::PointIndex2D(std::size_t max_points, std::size_t leaf_size)
    : leaf_size_(std::max<std::size_t>(leaf_size, 1)) {
  xy_.reserve(2 * max_points);
  index_.reserve(max_points);
  axis_.reserve(max_points);
  build_stack_.reserve(kMaxDepth * 2);
}

bool PointIndex2D::build(std::span<const Eigen::Vector2d> points) {
  xy_.clear();
  index_.clear();
  axis_.clear();
  if (points.size() > index_.capacity()) return false;
  for (std::uint32_t i = 0; i < points.size(); ++i) {
    xy_.push_back(points[i].x());
    xy_.push_back(points[i].y());
    index_.push_back(i);
  }
  axis_.resize(points.size(), 0);  // within capacity
  build_stack_.clear();
  build_stack_.push_back(Range{0, static_cast<std::uint32_t>(index_.size())});
  while (!build_stack_.empty()) {
    const Range r = build_stack_.back();
    build_stack_.pop_back();
    if (r.hi - r.lo <= leaf_size_) continue;
    double min_x = xy_[2 * index_[r.lo]];
    double max_x = min_x;
    double min_y = xy_[2 * index_[r.lo] + 1];
    double max_y = min_y;
    for (std::uint32_t k = r.lo + 1; k < r.hi; ++k) {
      const double px = xy_[2 * index_[k]];
      const double py = xy_[2 * index_[k] + 1];
      min_x = std::min(min_x, px);
      max_x = std::max(max_x, px);
      min_y = std::min(min_y, py);
      max_y = std::max(max_y, py);
    }
    const std::uint8_t axis = (max_y - min_y) > (max_x - min_x) ? 1 : 0;
    const std::uint32_t mid = r.lo + (r.hi - r.lo) / 2;
    std::nth_element(
        index_.begin() + r.lo, index_.begin() + mid, index_.begin() + r.hi,
        [&](std::uint32_t a, std::uint32_t b) { return xy_[2 * a + axis] < xy_[2 * b + axis]; });
    axis_[mid] = axis;
    // Depth-first: at most one pending sibling per level, so the stack stays within its capacity.
    build_stack_.push_back(Range{mid + 1, r.hi});
    build_stack_.push_back(Range{r.lo, mid});
  }
  return true;
}

// ---------------------------------------------------------------------------------------------
// Associator

Associator::Associator(const AssociationParams& params, int max_hypotheses, int max_tracks,
                       int max_clusters)
    : params_(params), index_(static_cast<std::size_t>(std::max(max_hypotheses, 0))) {
  const auto hyps = static_cast<std::size_t>(std::max(max_hypotheses, 0));
  const auto tracks = static_cast<std::size_t>(std::max(max_tracks, 0));
  const auto clusters = static_cast<std::size_t>(std::max(max_clusters, 0));
  positions_.reserve(hyps);
  candidates_.reserve(static_cast<std::size_t>(std::max(params.max_candidates, 1)));
  assignments_.reserve(tracks);
  track_hypothesis_.reserve(tracks);
  whole_used_.reserve(clusters);
  parts_used_.reserve(clusters);
}

void Associator::associate(std::span<const Hypothesis> hypotheses,
                           std::span<const Eigen::Matrix2d> measurement_cov,
                           std::size_t cluster_count, std::span<const TrackPrediction> tracks,
                           std::uint32_t height_sensor_mask) {
  candidates_.clear();
  assignments_.clear();
  track_hypothesis_.assign(tracks.size(), -1);
  whole_used_.assign(cluster_count, 0);
  parts_used_.assign(cluster_count, 0);

  positions_.clear();
  const std::size_t n = std::min(hypotheses.size(), positions_.capacity());
  for (std::size_t i = 0; i < n; ++i) positions_.push_back(hypotheses[i].position);
  if (n < hypotheses.size()) ++counters_.index_overflow;
  if (!index_.build(positions_)) ++counters_.index_overflow;

  const double gate_sigma = std::sqrt(params_.gate_mahalanobis_sq);
  for (std::uint32_t ti = 0; ti < tracks.size(); ++ti) {
    const TrackPrediction& t = tracks[ti];
    const double sigma = std::sqrt(std::max(largest_eigenvalue(t.covariance), 0.0));
    const double radius = std::min(params_.max_neighbourhood_m,
                                   params_.neighbourhood_m + t.extent_m + gate_sigma * sigma);
    index_.radius_search(t.position.x(), t.position.y(), radius, [&](std::uint32_t hi) {
      const Hypothesis& h = hypotheses[hi];
      // The gate first: most pairs of the neighbourhood end here.
      if (!(mahalanobis_sq(h.position, measurement_cov[hi], t) <= params_.gate_mahalanobis_sq)) {
        return;
      }
      if (candidates_.size() >= candidates_.capacity()) {
        ++counters_.candidate_overflow;
        return;
      }
      const DistanceTerms d = association_distance(h.position, measurement_cov[hi], h.features, t,
                                                   height_sensor_mask, params_);
      candidates_.push_back(AssociationCandidate{d.total(), hi, ti});
    });
  }
  std::sort(candidates_.begin(), candidates_.end(),
            [](const AssociationCandidate& a, const AssociationCandidate& b) {
              if (a.distance != b.distance) return a.distance < b.distance;
              if (a.hypothesis != b.hypothesis) return a.hypothesis < b.hypothesis;
              return a.track < b.track;
            });
  for (const AssociationCandidate& c : candidates_) {
    if (track_hypothesis_[c.track] >= 0) continue;
    const Hypothesis& h = hypotheses[c.hypothesis];
    if (!available(h)) continue;
    take(h);
    track_hypothesis_[c.track] = static_cast<std::int32_t>(c.hypothesis);
    assignments_.push_back(c);
  }
}

bool Associator::available(const Hypothesis& h) const {
  for (std::size_t k = 0; k < h.member_count; ++k) {
    const std::uint32_t c = h.members[k];
    if (c >= whole_used_.size()) return false;
    if (whole_used_[c] != 0) return false;
    if (h.part < 0) {
      if (parts_used_[c] != 0) return false;
    } else if ((parts_used_[c] & (1U << static_cast<unsigned>(h.part))) != 0) {
      return false;
    }
  }
  return true;
}

void Associator::take(const Hypothesis& h) {
  for (std::size_t k = 0; k < h.member_count; ++k) {
    const std::uint32_t c = h.members[k];
    if (h.part < 0) {
      whole_used_[c] = 1;
    } else {
      parts_used_[c] |= 1U << static_cast<unsigned>(h.part);
    }
  }
}

}  // namespace safetrack
