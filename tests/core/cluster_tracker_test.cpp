#include "safetrack/core/cluster_tracker.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

namespace safetrack {
namespace {

constexpr MonoTimeNs kCycleNs = 50'000'000;  // 20 Hz

class TrackerFixture : public ::testing::Test {
 protected:
  TrackerFixture()
      : grid_(grid_params()),
        clustering_(ClusteringParams{}, grid_.cells_per_side()),
        tracker_(ClusterTrackerParams{}, ClusteringParams{}.max_clusters,
                 grid_.cells_per_side() * grid_.cells_per_side()) {}

  static GridParams grid_params() {
    GridParams p;
    p.size_m = 10.0;
    p.resolution_m = 0.1;
    return p;
  }

  /// One cycle with small square objects (0.2 m wide, points every 0.05 m so that no float
  /// rounding at a cell border leaves a gap) centred at the given points.
  void cycle(const std::vector<std::pair<double, double>>& objects, Pose2D motion = {}) {
    grid_.clear();
    std::vector<ObstaclePoint> pts;
    for (const auto& [x, y] : objects) {
      for (int dx = -2; dx <= 2; ++dx) {
        for (int dy = -2; dy <= 2; ++dy) {
          pts.push_back(
              {static_cast<float>(x + 0.05 * dx), static_cast<float>(y + 0.05 * dy), 0.5F});
        }
      }
    }
    grid_.insert(0, pts);
    clustering_.run(grid_);
    now_ += kCycleNs;
    tracker_.update(clustering_, now_, motion);
  }

  FusionGrid grid_;
  Clustering clustering_;
  ClusterTracker tracker_;
  MonoTimeNs now_{1'000'000'000};
};

// An object seen in consecutive cycles keeps one id and is confirmed after confirm_hits.
TEST_F(TrackerFixture, KeepsIdAndConfirms) {
  cycle({{1.05, 1.05}});
  ASSERT_EQ(tracker_.tracks().size(), 1U);
  const auto id = tracker_.tracks()[0].id;
  EXPECT_EQ(tracker_.tracks()[0].state, TrackState::kTentative);
  cycle({{1.05, 1.05}});
  cycle({{1.05, 1.05}});
  ASSERT_EQ(tracker_.tracks().size(), 1U);
  EXPECT_EQ(tracker_.tracks()[0].id, id);
  EXPECT_EQ(tracker_.tracks()[0].state, TrackState::kConfirmed);
  EXPECT_FALSE(tracker_.tracks()[0].is_moving);
  EXPECT_GE(tracker_.footprint(tracker_.tracks()[0]).size(), 4U);
  EXPECT_LE(tracker_.footprint(tracker_.tracks()[0]).size(), 16U);
}

// An object walking at 1 m/s gets a velocity estimate near 1 m/s and is classified moving.
TEST_F(TrackerFixture, EstimatesVelocityOfAWalkingObject) {
  for (int k = 0; k < 60; ++k) cycle({{-2.0 + 0.05 * k, 0.55}});
  ASSERT_EQ(tracker_.tracks().size(), 1U);
  const Track& t = tracker_.tracks()[0];
  EXPECT_NEAR(t.vx_mps, 1.0, 0.1);
  EXPECT_NEAR(t.vy_mps, 0.0, 0.1);
  EXPECT_TRUE(t.is_moving);
}

// A static object seen while the robot drives forward stays stationary: ego-motion is removed.
TEST_F(TrackerFixture, EgoMotionCompensationKeepsStaticObjectsStatic) {
  // The robot drives one cell (0.1 m) per cycle, so the object's cells are exact every cycle.
  for (int k = 0; k < 30; ++k) {
    const double robot_x = 0.1 * k;  // 2 m/s forward
    cycle({{3.05 - robot_x, 0.55}}, Pose2D{k == 0 ? 0.0 : 0.1, 0.0, 0.0});
  }
  ASSERT_EQ(tracker_.tracks().size(), 1U);
  EXPECT_NEAR(tracker_.tracks()[0].vx_mps, 0.0, 0.05);
  EXPECT_FALSE(tracker_.tracks()[0].is_moving);
}

// A rotation of the robot rotates the track into the new frame.
TEST_F(TrackerFixture, EgoRotationMovesTrackIntoNewFrame) {
  cycle({{2.0, 0.05}});
  cycle({{2.0, 0.05}}, Pose2D{0.0, 0.0, 0.0});
  // Robot turns left by 90 degrees: the object now appears on its right.
  cycle({{0.05, -2.0}}, Pose2D{0.0, 0.0, std::numbers::pi / 2});
  ASSERT_EQ(tracker_.tracks().size(), 1U);
  EXPECT_EQ(tracker_.tracks()[0].hits, 3U);
}

// A track not seen for delete_after_misses cycles is removed; ids are never reused.
TEST_F(TrackerFixture, DeletesLostTracksAndNeverReusesIds) {
  for (int k = 0; k < 3; ++k) cycle({{1.05, 1.05}});
  const auto first_id = tracker_.tracks()[0].id;
  cycle({});
  ASSERT_EQ(tracker_.tracks().size(), 1U);
  EXPECT_EQ(tracker_.tracks()[0].state, TrackState::kCoasting);
  for (int k = 0; k < 5; ++k) cycle({});
  EXPECT_TRUE(tracker_.tracks().empty());
  cycle({{1.05, 1.05}});
  ASSERT_EQ(tracker_.tracks().size(), 1U);
  EXPECT_GT(tracker_.tracks()[0].id, first_id);
}

// A stamp that does not advance is skipped and counted, never a zero or negative dt.
TEST_F(TrackerFixture, SkipsNonAdvancingStamps) {
  cycle({{1.05, 1.05}});
  tracker_.update(clustering_, now_, Pose2D{});
  tracker_.update(clustering_, now_ - 1, Pose2D{});
  EXPECT_EQ(tracker_.counters().skipped_stamps, 2U);
}

// Two objects crossing the gate of each other keep their own ids (nearest pairs first).
TEST_F(TrackerFixture, TwoObjectsKeepTheirIds) {
  for (int k = 0; k < 5; ++k) cycle({{-1.05, 0.55}, {1.05, 0.55}});
  ASSERT_EQ(tracker_.tracks().size(), 2U);
  const auto left_id =
      tracker_.tracks()[0].x_m < 0 ? tracker_.tracks()[0].id : tracker_.tracks()[1].id;
  for (int k = 0; k < 5; ++k) cycle({{-1.05 + 0.02 * k, 0.55}, {1.05 - 0.02 * k, 0.55}});
  ASSERT_EQ(tracker_.tracks().size(), 2U);
  for (const Track& t : tracker_.tracks()) {
    if (t.x_m < 0) {
      EXPECT_EQ(t.id, left_id);
    }
  }
}

}  // namespace
}  // namespace safetrack
