// Constant-velocity prediction with growing, shape-enlarging uncertainty.
#include "safetrack/core/prediction.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>

#include "safety_test_support.hpp"

namespace safetrack {
namespace {

using test::cell_at;
using test::make_track;
using test::test_grid;

PredictionParams params() {
  PredictionParams p;
  p.horizon_s = 2.0;
  p.step_s = 0.1;
  p.accel_sigma_mps2 = 1.0;
  p.enlargement_sigmas = 2.0;
  p.max_tracks = 4;
  p.max_shape_cells = 8;
  return p;
}

TEST(Prediction, MovingTrackLandsAtConstantVelocityAndItsUncertaintyGrows) {
  Predictor predictor(params(), test_grid());
  const Track t = make_track(7, 1.0, 2.0, 0.5, -0.3, true);
  const std::array<GridCell, 1> cells{cell_at(1.0, 2.0)};
  ASSERT_TRUE(predictor.add(t, cells));
  ASSERT_EQ(predictor.tracks().size(), 1U);
  const PredictedTrack& p = predictor.tracks()[0];
  EXPECT_EQ(p.track_id, 7U);
  EXPECT_TRUE(p.moving);
  ASSERT_EQ(p.steps.size(), 21U);
  EXPECT_EQ(predictor.step_count(), 21);
  for (std::size_t k = 0; k < p.steps.size(); ++k) {
    const PredictedStep& s = p.steps[k];
    EXPECT_NEAR(s.t_s, 0.1 * static_cast<double>(k), 1e-12);
    EXPECT_NEAR(s.position.x(), 1.0 + 0.5 * s.t_s, 1e-12);
    EXPECT_NEAR(s.position.y(), 2.0 - 0.3 * s.t_s, 1e-12);
    if (k > 0) {
      EXPECT_GT(s.covariance(0, 0), p.steps[k - 1].covariance(0, 0));
      EXPECT_GT(s.sigma_m, p.steps[k - 1].sigma_m);
      EXPECT_GT(s.radius_m, p.steps[k - 1].radius_m);
    }
  }
  // Hand-propagated first step: P00 + dt^2 P22 + sigma_a^2 dt^4 / 4.
  EXPECT_NEAR(p.steps[0].covariance(0, 0), 0.0025, 1e-15);
  EXPECT_NEAR(p.steps[1].covariance(0, 0), 0.0025 + 0.01 * 0.01 + 0.0001 / 4.0, 1e-12);
  // Radius: k sigma plus half the cell diagonal.
  EXPECT_NEAR(p.steps[0].radius_m, 2.0 * 0.05 + 0.5 * std::sqrt(2.0) * 0.1, 1e-12);
}

TEST(Prediction, StationaryTrackStaysWithItsCovariance) {
  Predictor predictor(params(), test_grid());
  // Some velocity, but the tracker says it stands.
  const Track t = make_track(3, -1.0, 0.5, 0.2, 0.1, false);
  ASSERT_TRUE(predictor.add(t, {}));
  const PredictedTrack& p = predictor.tracks()[0];
  EXPECT_FALSE(p.moving);
  EXPECT_EQ(p.velocity, Eigen::Vector2d::Zero());
  for (const PredictedStep& s : p.steps) {
    EXPECT_EQ(s.position, Eigen::Vector2d(-1.0, 0.5));
    EXPECT_EQ(s.covariance, p.steps[0].covariance);
  }
}

TEST(Prediction, AssumeStationaryHoldsAMovingTrack) {
  Predictor predictor(params(), test_grid());
  const Track t = make_track(3, -1.0, 0.5, 1.0, 0.0, true);
  ASSERT_TRUE(predictor.add(t, {}, /*assume_stationary=*/true));
  const PredictedTrack& p = predictor.tracks()[0];
  EXPECT_FALSE(p.moving);
  EXPECT_EQ(p.steps.back().position, Eigen::Vector2d(-1.0, 0.5));
}

TEST(Prediction, ShapeIsTheFootprintAsOffsetsFromTheTrack) {
  Predictor predictor(params(), test_grid());
  const Track t = make_track(1, 2.0, 0.0, 1.0, 0.0, true);
  const GridGeometry g = test_grid();
  const std::array<GridCell, 3> cells{cell_at(2.05, 0.05), cell_at(2.25, 0.05),
                                      cell_at(2.05, -0.25)};
  ASSERT_TRUE(predictor.add(t, cells));
  const PredictedTrack& p = predictor.tracks()[0];
  ASSERT_EQ(p.shape_offsets.size(), 3U);
  double extent = 0.0;
  for (std::size_t i = 0; i < cells.size(); ++i) {
    const Eigen::Vector2d centre(g.center_x(cells[i].ix), g.center_y(cells[i].iy));
    EXPECT_NEAR((p.shape_offsets[i] - (centre - Eigen::Vector2d(2.0, 0.0))).norm(), 0.0, 1e-12);
    extent = std::max(extent, p.shape_offsets[i].norm());
  }
  EXPECT_NEAR(p.shape_extent_m, extent, 1e-12);
  EXPECT_EQ(predictor.counters().shape_overflow, 0U);
}

TEST(Prediction, FootprintBeyondTheBufferBecomesACoveringDisc) {
  Predictor predictor(params(), test_grid());  // 8 cells in all
  std::array<GridCell, 10> cells{};
  for (int i = 0; i < 10; ++i) cells[static_cast<std::size_t>(i)] = cell_at(0.05 + 0.1 * i, 3.05);
  ASSERT_TRUE(predictor.add(make_track(1, 0.5, 3.0, 0.0, 0.0, false), cells));
  const PredictedTrack& p = predictor.tracks()[0];
  ASSERT_EQ(p.shape_offsets.size(), 1U);
  EXPECT_EQ(p.shape_offsets[0], Eigen::Vector2d::Zero());
  EXPECT_GT(p.shape_extent_m, 0.45);
  // The disc covers the farthest cell centre.
  EXPECT_GE(p.steps[0].radius_m, p.shape_extent_m);
  EXPECT_EQ(predictor.counters().shape_overflow, 1U);
}

TEST(Prediction, TracksBeyondMaxTracksAndNonFiniteTracksAreCounted) {
  Predictor predictor(params(), test_grid());  // 4 tracks
  for (int i = 0; i < 4; ++i) EXPECT_TRUE(predictor.add(make_track(1, 0, 0, 0, 0, false), {}));
  EXPECT_FALSE(predictor.add(make_track(5, 0, 0, 0, 0, false), {}));
  EXPECT_EQ(predictor.counters().track_overflow, 1U);
  predictor.clear();
  EXPECT_TRUE(predictor.tracks().empty());
  EXPECT_FALSE(predictor.add(make_track(6, std::nan(""), 0, 0, 0, false), {}));
  EXPECT_EQ(predictor.counters().not_finite, 1U);
}

}  // namespace
}  // namespace safetrack
