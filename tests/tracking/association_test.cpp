#include "safetrack/core/association.hpp"

#include <gtest/gtest.h>
#include <nanoflann.hpp>

#include <algorithm>
#include <cmath>
#include <random>
#include <set>
#include <tuple>
#include <utility>
#include <vector>

#include "safetrack/core/kalman_cv.hpp"

namespace safetrack {
namespace {

ObjectFeatures features(std::uint32_t cells, std::uint32_t mask = 1U, std::uint32_t points = 10) {
  ObjectFeatures f;
  f.cell_count = cells;
  f.sensor_mask = mask;
  for (std::size_t s = 0; s < kMaxSensors; ++s) {
    if (mask & (1U << s)) f.points_per_sensor[s] = points;
  }
  return f;
}

Hypothesis hypothesis(HypothesisKind kind, std::initializer_list<std::uint32_t> members,
                      std::int8_t part, double x, double y, std::uint32_t cells) {
  Hypothesis h;
  h.kind = kind;
  for (const std::uint32_t m : members) h.members[h.member_count++] = m;
  h.part = part;
  h.position = Eigen::Vector2d(x, y);
  h.features = features(cells);
  return h;
}

TrackPrediction track(double x, double y, std::uint32_t cells, double var = 0.01) {
  TrackPrediction t;
  t.position = Eigen::Vector2d(x, y);
  t.covariance = var * Eigen::Matrix2d::Identity();
  t.features = features(cells);
  t.extent_m = 0.1;
  return t;
}

// d_G against a hand computation: S = P + R = diag(1, 2), y = (1, 2): Mahalanobis^2 = 1 + 4 / 2;
// cells 6 vs 4: w_cells * 2 / 6.
TEST(Association, GeometricDistanceMatchesHandComputation) {
  AssociationParams p;
  p.cell_count_weight = 2.0;
  TrackPrediction o;
  o.position = Eigen::Vector2d(0.0, 0.0);
  o.covariance = Eigen::Vector2d(0.5, 1.0).asDiagonal();
  o.features = features(4);
  const Eigen::Matrix2d R = Eigen::Vector2d(0.5, 1.0).asDiagonal();
  const DistanceTerms d = association_distance(Eigen::Vector2d(1.0, 2.0), R, features(6), o, 0U, p);
  EXPECT_NEAR(d.mahalanobis_sq, 3.0, 1e-12);
  EXPECT_NEAR(d.cell_term, 2.0 / 3.0, 1e-12);
  EXPECT_NEAR(d.geometric, 3.0 + 2.0 / 3.0, 1e-12);
}

// d_S against a hand computation: sensors 0 (2D) and 1 (3D) saw both, sensor 2 only the
// hypothesis. d_0 = |10 - 8| / 10 = 0.2; d_1 = |5 - 10| / 10 + (|1.7 - 1.5| + |0.1 - 0.3|) = 0.9;
// d_S = mean = 0.55.
TEST(Association, SensorDistanceMatchesHandComputation) {
  AssociationParams p;
  p.point_count_weight = 1.0;
  p.height_weight_per_m = 1.0;
  ObjectFeatures h;
  h.sensor_mask = 0b111;
  h.points_per_sensor[0] = 10;
  h.points_per_sensor[1] = 5;
  h.points_per_sensor[2] = 7;
  h.min_z_m = 0.1F;
  h.max_z_m = 1.7F;
  ObjectFeatures o;
  o.sensor_mask = 0b011;
  o.points_per_sensor[0] = 8;
  o.points_per_sensor[1] = 10;
  o.min_z_m = 0.3F;
  o.max_z_m = 1.5F;
  const std::uint32_t depth_sensors = 0b010;
  EXPECT_NEAR(sensor_feature_distance(h, o, 0, false, p), 0.2, 1e-12);
  EXPECT_NEAR(sensor_feature_distance(h, o, 1, true, p), 0.9, 1e-6);
  bool common = false;
  EXPECT_NEAR(sensor_distance(h, o, depth_sensors, p, &common), 0.55, 1e-6);
  EXPECT_TRUE(common);
  // The same sensor as a 2D sensor: heights do not count.
  EXPECT_NEAR(sensor_distance(h, o, 0U, p), 0.35, 1e-12);
}

// No sensor saw both: d_S is the constant penalty d_P, and it adds to d_G in the total.
TEST(Association, NoCommonSensorGivesThePenalty) {
  AssociationParams p;
  p.no_common_sensor_penalty = 1.5;
  TrackPrediction o = track(0.0, 0.0, 4);
  o.features.sensor_mask = 0b011;
  ObjectFeatures h = features(4, 0b100);
  bool common = true;
  EXPECT_DOUBLE_EQ(sensor_distance(h, o.features, 0U, p, &common), 1.5);
  EXPECT_FALSE(common);
  const DistanceTerms d = association_distance(Eigen::Vector2d(0.0, 0.0),
                                               0.01 * Eigen::Matrix2d::Identity(), h, o, 0U, p);
  EXPECT_DOUBLE_EQ(d.total(), d.geometric + 1.5);
}

struct Cloud {
  std::vector<Eigen::Vector2d> pts;
  std::size_t kdtree_get_point_count() const { return pts.size(); }
  double kdtree_get_pt(std::size_t i, std::size_t dim) const {
    return pts[i][static_cast<int>(dim)];
  }
  template <class Bbox>
  bool kdtree_get_bbox(Bbox&) const {
    return false;
  }
};

// The k-d tree finds exactly the points brute force finds, and the points nanoflann finds, for
// random clouds (uniform, clustered on a line, with duplicates) and random radii.
TEST(Association, KdTreeRadiusSearchEqualsBruteForceAndNanoflann) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-8.0, 8.0);
  std::uniform_real_distribution<double> r01(0.0, 1.0);
  for (int trial = 0; trial < 6; ++trial) {
    Cloud cloud;
    const int n = trial == 0 ? 0 : (trial == 1 ? 5 : 3000);
    for (int i = 0; i < n; ++i) {
      if (trial == 3) {
        cloud.pts.emplace_back(u(rng), 1.0);  // all on one line
      } else if (trial == 4 && i % 2 == 1) {
        cloud.pts.push_back(cloud.pts.back());  // duplicates
      } else {
        cloud.pts.emplace_back(u(rng), u(rng));
      }
    }
    PointIndex2D index(4000);
    ASSERT_TRUE(index.build(cloud.pts));
    using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, Cloud>,
                                                     Cloud, 2, std::uint32_t>;
    Tree tree(2, cloud, nanoflann::KDTreeSingleIndexAdaptorParams(10));
    tree.buildIndex();
    for (int q = 0; q < 300; ++q) {
      const double qx = u(rng);
      const double qy = trial == 3 ? 1.0 + 0.1 * r01(rng) : u(rng);
      const double radius = 2.0 * r01(rng);
      std::set<std::uint32_t> brute;
      for (std::uint32_t i = 0; i < cloud.pts.size(); ++i) {
        if ((cloud.pts[i] - Eigen::Vector2d(qx, qy)).squaredNorm() <= radius * radius) {
          brute.insert(i);
        }
      }
      std::set<std::uint32_t> found;
      index.radius_search(qx, qy, radius, [&](std::uint32_t i) {
        EXPECT_TRUE(found.insert(i).second) << "reported twice";
      });
      EXPECT_EQ(found, brute) << "trial " << trial << " query " << q;
      if (n == 0) continue;
      std::vector<std::pair<std::uint32_t, double>> matches;
      nanoflann::SearchParams sp;
      sp.sorted = false;
      const double query[2] = {qx, qy};
      tree.radiusSearch(query, radius * radius, matches, sp);
      std::set<std::uint32_t> nano;
      for (const auto& m : matches) nano.insert(m.first);
      EXPECT_EQ(nano, brute) << "nanoflann, trial " << trial << " query " << q;
    }
  }
}

// More points than the index holds: build() refuses and the index is empty (no allocation).
TEST(Association, KdTreeRefusesMorePointsThanItsCapacity) {
  PointIndex2D index(2);
  const std::vector<Eigen::Vector2d> pts(3, Eigen::Vector2d::Zero());
  EXPECT_FALSE(index.build(pts));
  EXPECT_EQ(index.size(), 0U);
}

// The associator's candidate pairs are exactly the brute-force pairs: within the track's search
// radius and the Mahalanobis gate.
TEST(Association, KdTreeCandidatesEqualBruteForce) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-8.0, 8.0);
  std::uniform_real_distribution<double> r01(0.0, 1.0);
  std::vector<Hypothesis> hyps;
  std::vector<Eigen::Matrix2d> R;
  for (std::uint32_t i = 0; i < 1500; ++i) {
    hyps.push_back(hypothesis(HypothesisKind::kCluster, {i}, -1, u(rng), u(rng), 1 + i % 7));
    R.push_back((0.005 + 0.05 * r01(rng)) * Eigen::Matrix2d::Identity());
  }
  std::vector<TrackPrediction> tracks;
  for (int i = 0; i < 400; ++i) {
    TrackPrediction t = track(u(rng), u(rng), 1 + i % 5, 0.001 + 0.2 * r01(rng));
    t.extent_m = 0.5 * r01(rng);
    tracks.push_back(t);
  }
  AssociationParams p;
  Associator a(p, 2000, 500, 2000);
  a.associate(hyps, R, hyps.size(), tracks, 0U);
  std::set<std::pair<std::uint32_t, std::uint32_t>> from_tree;
  for (const AssociationCandidate& c : a.candidates()) from_tree.insert({c.hypothesis, c.track});
  std::set<std::pair<std::uint32_t, std::uint32_t>> brute;
  for (std::uint32_t ti = 0; ti < tracks.size(); ++ti) {
    const TrackPrediction& t = tracks[ti];
    const double radius =
        std::min(p.max_neighbourhood_m, p.neighbourhood_m + t.extent_m +
                                            std::sqrt(p.gate_mahalanobis_sq) *
                                                std::sqrt(largest_eigenvalue(t.covariance)));
    for (std::uint32_t hi = 0; hi < hyps.size(); ++hi) {
      if ((hyps[hi].position - t.position).norm() > radius) continue;
      const DistanceTerms d =
          association_distance(hyps[hi].position, R[hi], hyps[hi].features, t, 0U, p);
      if (d.mahalanobis_sq <= p.gate_mahalanobis_sq) brute.insert({hi, ti});
    }
  }
  EXPECT_GT(brute.size(), 100U);
  EXPECT_EQ(from_tree, brute);
  // Candidates come sorted by ascending distance.
  for (std::size_t k = 1; k < a.candidates().size(); ++k) {
    EXPECT_LE(a.candidates()[k - 1].distance, a.candidates()[k].distance);
  }
}

class GreedyFixture : public ::testing::Test {
 protected:
  void run(std::size_t clusters) {
    R_.assign(hyps_.size(), 0.01 * Eigen::Matrix2d::Identity());
    associator_.associate(hyps_, R_, clusters, tracks_, 0U);
  }
  std::vector<Hypothesis> hyps_;
  std::vector<Eigen::Matrix2d> R_;
  std::vector<TrackPrediction> tracks_;
  Associator associator_{AssociationParams{}, 64, 16, 16};
};

// Pairs are taken by ascending distance; each track and each hypothesis at most once. Offsets:
// (h0, t0) 0.04, (h1, t1) 0.05, (h0, t2) 0.06, (h1, t2) 0.15, (h1, t0) 0.25, (h0, t1) 0.26:
// all six are candidates; t2 comes after both hypotheses are taken and gets nothing.
TEST_F(GreedyFixture, TakesPairsByAscendingDistanceExclusively) {
  hyps_ = {hypothesis(HypothesisKind::kCluster, {0}, -1, 0.04, 0.0, 4),
           hypothesis(HypothesisKind::kCluster, {1}, -1, 0.25, 0.0, 4)};
  tracks_ = {track(0.0, 0.0, 4), track(0.3, 0.0, 4), track(0.1, 0.0, 4)};
  run(2);
  ASSERT_EQ(associator_.candidates().size(), 6U);
  ASSERT_EQ(associator_.assignments().size(), 2U);
  EXPECT_EQ(associator_.assignments()[0].hypothesis, 0U);
  EXPECT_EQ(associator_.assignments()[0].track, 0U);
  EXPECT_EQ(associator_.assignments()[1].hypothesis, 1U);
  EXPECT_EQ(associator_.assignments()[1].track, 1U);
  EXPECT_EQ(associator_.hypothesis_of_track(2), -1);
}

// Taking a cluster makes every composite containing it unavailable: the second track cannot
// take the composite and gets the other cluster.
TEST_F(GreedyFixture, TakingAClusterInvalidatesItsComposites) {
  hyps_ = {hypothesis(HypothesisKind::kCluster, {0}, -1, 0.0, 0.0, 4),
           hypothesis(HypothesisKind::kCluster, {1}, -1, 0.4, 0.0, 4),
           hypothesis(HypothesisKind::kComposite, {0, 1}, -1, 0.2, 0.0, 8)};
  tracks_ = {track(0.0, 0.0, 4), track(0.22, 0.0, 8, 0.02)};
  run(2);
  EXPECT_EQ(associator_.hypothesis_of_track(0), 0);
  EXPECT_EQ(associator_.hypothesis_of_track(1), 1);  // not the composite (2)
  EXPECT_FALSE(associator_.available(hyps_[2]));
}

// Taking a composite makes its clusters unavailable: the second track gets nothing.
TEST_F(GreedyFixture, TakingACompositeInvalidatesItsClusters) {
  hyps_ = {hypothesis(HypothesisKind::kCluster, {0}, -1, 0.0, 0.0, 4),
           hypothesis(HypothesisKind::kCluster, {1}, -1, 0.4, 0.0, 4),
           hypothesis(HypothesisKind::kComposite, {0, 1}, -1, 0.2, 0.0, 8)};
  tracks_ = {track(0.2, 0.0, 8), track(0.03, 0.0, 4)};
  run(2);
  EXPECT_EQ(associator_.hypothesis_of_track(0), 2);
  EXPECT_EQ(associator_.hypothesis_of_track(1), -1);
  EXPECT_FALSE(associator_.available(hyps_[0]));
  EXPECT_FALSE(associator_.available(hyps_[1]));
  EXPECT_TRUE(associator_.cluster_used(0));
  EXPECT_TRUE(associator_.cluster_used(1));
}

// Split parts of one cluster can feed two tracks; taking a part makes the whole cluster (and its
// composites) unavailable but not the other part.
TEST_F(GreedyFixture, SplitPartsOfOneClusterFeedTwoTracks) {
  hyps_ = {hypothesis(HypothesisKind::kCluster, {0}, -1, 0.5, 0.0, 69),
           hypothesis(HypothesisKind::kSplit, {0}, 0, 0.6, 0.0, 60),
           hypothesis(HypothesisKind::kSplit, {0}, 1, 0.0, 0.0, 9)};
  tracks_ = {track(0.6, 0.0, 60), track(0.0, 0.0, 9)};
  run(1);
  EXPECT_EQ(associator_.hypothesis_of_track(0), 1);
  EXPECT_EQ(associator_.hypothesis_of_track(1), 2);
  EXPECT_FALSE(associator_.available(hyps_[0]));
}

// Taking the whole cluster makes all its split parts unavailable: each cell feeds one track.
TEST_F(GreedyFixture, TakingTheWholeClusterInvalidatesItsParts) {
  hyps_ = {hypothesis(HypothesisKind::kCluster, {0}, -1, 0.5, 0.0, 69),
           hypothesis(HypothesisKind::kSplit, {0}, 0, 0.6, 0.0, 60),
           hypothesis(HypothesisKind::kSplit, {0}, 1, 0.0, 0.0, 9)};
  tracks_ = {track(0.5, 0.0, 69), track(0.05, 0.0, 9)};
  run(1);
  EXPECT_EQ(associator_.hypothesis_of_track(0), 0);
  EXPECT_EQ(associator_.hypothesis_of_track(1), -1);
  EXPECT_FALSE(associator_.available(hyps_[1]));
  EXPECT_FALSE(associator_.available(hyps_[2]));
}

// Pairs outside the search radius or the Mahalanobis gate are no candidates.
TEST_F(GreedyFixture, FarPairsAreNoCandidates) {
  hyps_ = {hypothesis(HypothesisKind::kCluster, {0}, -1, 5.0, 0.0, 4),
           hypothesis(HypothesisKind::kCluster, {1}, -1, 0.0, 0.6, 4)};
  tracks_ = {track(0.0, 0.0, 4, 0.001)};
  run(2);
  EXPECT_TRUE(associator_.candidates().empty());
  EXPECT_EQ(associator_.hypothesis_of_track(0), -1);
}

// Candidates beyond max_candidates are counted, not stored; association still runs.
TEST(Association, CandidateOverflowIsCounted) {
  AssociationParams p;
  p.max_candidates = 2;
  Associator a(p, 8, 4, 8);
  const std::vector<Hypothesis> hyps{hypothesis(HypothesisKind::kCluster, {0}, -1, 0.0, 0.0, 4),
                                     hypothesis(HypothesisKind::kCluster, {1}, -1, 0.1, 0.0, 4),
                                     hypothesis(HypothesisKind::kCluster, {2}, -1, 0.2, 0.0, 4)};
  const std::vector<Eigen::Matrix2d> R(3, 0.01 * Eigen::Matrix2d::Identity());
  const std::vector<TrackPrediction> tracks{track(0.1, 0.0, 4)};
  a.associate(hyps, R, 3, tracks, 0U);
  EXPECT_EQ(a.candidates().size(), 2U);
  EXPECT_EQ(a.counters().candidate_overflow, 1U);
  EXPECT_GE(a.hypothesis_of_track(0), 0);
}

}  // namespace
}  // namespace safetrack
