#include "safetrack/core/tracker.hpp"

#include "safetrack/core/pose2d.hpp"
#include "safetrack/core/prediction.hpp"
#include "safetrack/core/safety_decision.hpp"
#include "safetrack/core/safety_policy.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <optional>
#include <random>
#include <set>
#include <string>
#include <type_traits>
#include <vector>

namespace safetrack {
namespace {

constexpr MonoTimeNs kCycleNs = 50'000'000;  // 20 Hz

GridParams small_grid() {
  GridParams p;
  p.size_m = 10.0;
  p.resolution_m = 0.1;
  return p;
}

struct Box {
  int ix0, iy0, ix1, iy1;  ///< inclusive cell range
};

/// The method without composite and split hypotheses.
TrackerParams baseline() {
  TrackerParams p;
  p.hypotheses.composite_enabled = false;
  p.hypotheses.split_enabled = false;
  return p;
}

/// The baseline without the fragment and duplicate steps either: clusters only.
TrackerParams clusters_only() {
  TrackerParams p = baseline();
  p.fragment_gap_m = 0.0;
  p.birth_group_radius_m = 0.0;
  p.duplicate_merge_cycles = 0;
  return p;
}

class TrackerFixture : public ::testing::Test {
 protected:
  explicit TrackerFixture(const TrackerParams& params = TrackerParams{})
      : geometry_(GridGeometry::of(small_grid())),
        grid_(small_grid()),
        clustering_(ClusteringParams{}, grid_.cells_per_side()) {
    reset(params);
  }

  void reset(const TrackerParams& params) {
    tracker_.emplace(params, ClusteringParams{}.max_clusters,
                     grid_.cells_per_side() * grid_.cells_per_side(), small_grid());
    now_ = 1'000'000'000;
  }

  /// One cycle with one point per cell of `boxes` (sensor 0).
  void cycle(const std::vector<Box>& boxes, Pose2D motion = {}, MonoTimeNs dt = kCycleNs) {
    fill(boxes);
    now_ += dt;
    tracker_->update(clustering_, now_, motion, &grid_);
  }

  void fill(const std::vector<Box>& boxes) {
    grid_.clear();
    std::vector<ObstaclePoint> pts;
    for (const Box& b : boxes) {
      for (int iy = b.iy0; iy <= b.iy1; ++iy) {
        for (int ix = b.ix0; ix <= b.ix1; ++ix) {
          pts.push_back({static_cast<float>(geometry_.center_x(ix)),
                         static_cast<float>(geometry_.center_y(iy)), 0.3F});
        }
      }
    }
    grid_.insert(0, pts);
    clustering_.run(grid_);
  }

  /// A square of `n` x `n` cells with its lower left cell nearest to (x, y).
  Box square_at(double x, double y, int n) const {
    GridCell c;
    geometry_.cell_at(x, y, c);
    return Box{c.ix, c.iy, c.ix + n - 1, c.iy + n - 1};
  }

  const Track* find(std::uint64_t id) const {
    for (const Track& t : tracker_->tracks()) {
      if (t.id == id) return &t;
    }
    return nullptr;
  }

  const Track* nearest(double x, double y) const {
    const Track* best = nullptr;
    double best_d = std::numeric_limits<double>::infinity();
    for (const Track& t : tracker_->tracks()) {
      const double d = std::hypot(t.x_m - x, t.y_m - y);
      if (d < best_d) {
        best_d = d;
        best = &t;
      }
    }
    return best;
  }

  GridGeometry geometry_;
  FusionGrid grid_;
  Clustering clustering_;
  std::optional<Tracker> tracker_;
  MonoTimeNs now_{1'000'000'000};
};

// The key composite case: a person seen as one blob (feet together), then as two feet 0.3 m
// apart. The composite hypothesis (both feet) wins association: one track, same id, at the
// person's centre. With clusters only (no composite, no fragment step) the track follows one
// foot and the other foot starts a second track; with composites off but the fragment step on,
// the second foot joins the track after association instead.
TEST_F(TrackerFixture, CompositeWinsWhenOnePersonAppearsAsTwoFeet) {
  const Box together{50, 50, 56, 51};
  const std::vector<Box> feet{{50, 50, 51, 51}, {55, 50, 56, 51}};  // gap: cells 52..54
  const double centre_x = geometry_.center_x(53);
  for (int k = 0; k < 5; ++k) cycle({together});
  ASSERT_EQ(tracker_->tracks().size(), 1U);
  const std::uint64_t id = tracker_->tracks()[0].id;
  for (int k = 0; k < 10; ++k) {
    cycle(feet);
    ASSERT_EQ(tracker_->tracks().size(), 1U) << "frame " << k;
    const Track& t = tracker_->tracks()[0];
    EXPECT_EQ(t.id, id);
    EXPECT_EQ(t.measured_by, 2) << "composite";
    EXPECT_NEAR(t.x_m, centre_x, 0.05);
    EXPECT_EQ(tracker_->footprint(t).size(), 8U);
  }
  EXPECT_GE(tracker_->counters().composites_taken, 10U);
  EXPECT_EQ(tracker_->counters().fragments_absorbed, 0U);

  // Clusters only: one foot explains the track, which drifts to it; the other starts a track.
  reset(clusters_only());
  for (int k = 0; k < 5; ++k) cycle({together});
  for (int k = 0; k < 10; ++k) cycle(feet);
  ASSERT_EQ(tracker_->tracks().size(), 2U);
  const Track* first = find(id);
  ASSERT_NE(first, nullptr);
  EXPECT_EQ(first->measured_by, 1);
  EXPECT_GT(std::abs(first->x_m - centre_x), 0.15);

  // Composites off, fragment step on: one foot is taken, the other joins it afterwards.
  reset(baseline());
  for (int k = 0; k < 5; ++k) cycle({together});
  for (int k = 0; k < 10; ++k) cycle(feet);
  ASSERT_EQ(tracker_->tracks().size(), 1U);
  EXPECT_EQ(tracker_->tracks()[0].measured_by, 1);
  EXPECT_EQ(tracker_->counters().fragments_absorbed, 10U);
}

// The key split case: a person walks up to a table until their cells touch (one cluster), stays,
// and walks away. The split hypotheses keep both tracks measured with their own ids, and the
// table where it is. Without splits, the merged cluster feeds one track only.
TEST_F(TrackerFixture, SplitHypothesisKeepsAPersonAndATableApart) {
  const Box table{60, 40, 69, 45};
  auto person = [](int x0) { return Box{x0, 42, x0 + 2, 44}; };
  // x0 of the person per frame: 45 -> 57 at one cell every two frames, 20 frames touching
  // (cells 57..59 next to the table's 60), then back.
  std::vector<int> path;
  for (int k = 0; k <= 24; ++k) path.push_back(45 + k / 2);
  for (int k = 0; k < 20; ++k) path.push_back(57);
  for (int k = 0; k <= 12; ++k) path.push_back(57 - k / 2);
  const double table_x = 0.5 * (geometry_.center_x(60) + geometry_.center_x(69));

  auto run = [&](const TrackerParams& params, int* both_measured, int* touching) {
    reset(params);
    std::uint64_t table_id = 0;
    std::uint64_t person_id = 0;
    bool ids_kept = true;
    *both_measured = 0;
    *touching = 0;
    for (std::size_t k = 0; k < path.size(); ++k) {
      cycle({table, person(path[k])});
      const double px = geometry_.center_x(path[k] + 1);
      const Track* t = nearest(table_x, geometry_.center_y(42) + 0.05);
      const Track* p = nearest(px, geometry_.center_y(43));
      if (k == 10) {
        table_id = t->id;
        person_id = p->id;
      }
      if (k > 10) {
        ids_kept = ids_kept && find(table_id) != nullptr && find(person_id) != nullptr;
      }
      if (k > 25 && k < 45) {  // touching since frame 24
        ++*touching;
        const Track* tt = find(table_id);
        const Track* pt = find(person_id);
        if (tt != nullptr && pt != nullptr && tt->measured_by != 0 && pt->measured_by != 0) {
          ++*both_measured;
          EXPECT_NEAR(tt->x_m, table_x, 0.05);
          EXPECT_EQ(tt->measured_by, 3) << "split";
          EXPECT_EQ(pt->measured_by, 3) << "split";
          EXPECT_NEAR(pt->x_m, geometry_.center_x(58), 0.15);
        }
      }
    }
    return ids_kept;
  };
  int both = 0;
  int touching = 0;
  EXPECT_TRUE(run(TrackerParams{}, &both, &touching));
  EXPECT_EQ(touching, 19);
  EXPECT_EQ(both, touching);
  EXPECT_GT(tracker_->counters().splits_taken, 30U);

  TrackerParams no_split;
  no_split.hypotheses.split_enabled = false;
  run(no_split, &both, &touching);
  EXPECT_EQ(both, 0) << "without splits the merged cluster feeds only one track";
}

// A walking target hidden for 0.5 s coasts on its velocity and keeps its id when it reappears.
TEST_F(TrackerFixture, WalkingTargetKeepsOneIdAcrossOcclusion) {
  std::uint64_t id = 0;
  for (int k = 0; k < 70; ++k) {
    const double x = -3.0 + 0.05 * k;  // 1 m/s
    const bool hidden = k >= 31 && k <= 40;
    cycle(hidden ? std::vector<Box>{} : std::vector<Box>{square_at(x, 0.5, 2)});
    ASSERT_EQ(tracker_->tracks().size(), 1U) << "frame " << k;
    const Track& t = tracker_->tracks()[0];
    if (k == 0) id = t.id;
    EXPECT_EQ(t.id, id) << "frame " << k;
    if (hidden) {
      EXPECT_EQ(t.state, TrackState::kCoasting) << "frame " << k;
      EXPECT_NEAR(t.x_m, x + 0.05, 0.2) << "coasting on its velocity, frame " << k;
      EXPECT_GT(tracker_->footprint(t).size(), 0U) << "the predicted shape is reported";
    } else if (k > 5) {
      EXPECT_EQ(t.state, TrackState::kConfirmed) << "frame " << k;
    }
  }
  EXPECT_TRUE(tracker_->tracks()[0].is_moving);
  EXPECT_EQ(tracker_->counters().created, 1U);
}

// A target walking at 1 m/s gets a converged velocity near 1 m/s and is classified as moving;
// a young track's velocity is not converged.
TEST_F(TrackerFixture, WalkingTargetHasAConvergedVelocityAndMoves) {
  cycle({square_at(-3.0, 0.5, 2)});
  EXPECT_FALSE(tracker_->tracks()[0].velocity_converged);
  EXPECT_FALSE(tracker_->tracks()[0].is_moving);
  for (int k = 1; k < 60; ++k) cycle({square_at(-3.0 + 0.05 * k, 0.5, 2)});
  ASSERT_EQ(tracker_->tracks().size(), 1U);
  const Track& t = tracker_->tracks()[0];
  EXPECT_TRUE(t.velocity_converged);
  EXPECT_NEAR(t.vx_mps, 1.0, 0.15);
  EXPECT_NEAR(t.vy_mps, 0.0, 0.15);
  EXPECT_TRUE(t.is_moving);
}

// A stationary target whose edge cells flicker (noise) for 30 s never becomes moving and keeps
// its id.
TEST_F(TrackerFixture, StationaryTargetNeverBecomesMoving) {
  std::mt19937 rng(3);
  std::uniform_int_distribution<int> flick(-1, 1);
  std::uint64_t id = 0;
  for (int k = 0; k < 600; ++k) {
    // A 4 x 4 object whose right and top edges come and go by one cell.
    Box b{40, 40, 43 + flick(rng), 43 + flick(rng)};
    cycle({b});
    ASSERT_EQ(tracker_->tracks().size(), 1U);
    const Track& t = tracker_->tracks()[0];
    if (k == 0) id = t.id;
    EXPECT_EQ(t.id, id);
    ASSERT_FALSE(t.is_moving) << "frame " << k << " v " << t.vx_mps << " " << t.vy_mps;
  }
}

// The moving evidence: a fragment of a static wall, seen as a line of cells whose visible part
// slides (cells appear at one end and vanish at the other: 0.3 m in 10 cycles), then dies.
// Its velocity estimate passes the speed test, but it has not moved moving_min_displacement_m
// from where it was born, so with the evidence rule it never becomes moving; without, it does.
TEST_F(TrackerFixture, DriftingStaticFragmentNeverBecomesMovingWithTheEvidenceRule) {
  auto run = [&](const TrackerParams& params) {
    reset(params);
    int moving_cycles = 0;
    // A 3 x 2 cell fragment that, once its track is confirmed, is seen one cell further on in
    // 3 cycles (a new beam hit at one end, the last one at the other end lost): 0.3 m in all.
    constexpr int kShift[] = {0, 0, 0, 0, 0, 0, 1, 2, 3, 3, 3};
    for (int k = 0; k <= 10; ++k) {
      cycle({Box{40 + kShift[k], 20, 42 + kShift[k], 21}});
      for (const Track& t : tracker_->tracks()) moving_cycles += t.is_moving ? 1 : 0;
    }
    for (int k = 0; k < 40; ++k) {  // gone: the track coasts and is deleted
      cycle({});
      for (const Track& t : tracker_->tracks()) moving_cycles += t.is_moving ? 1 : 0;
    }
    EXPECT_TRUE(tracker_->tracks().empty());
    return moving_cycles;
  };
  TrackerParams without = TrackerParams{};
  without.moving_min_displacement_m = 0.0;
  EXPECT_GT(run(without), 0) << "the speed test alone is fooled by the fragment";
  EXPECT_EQ(run(TrackerParams{}), 0);
}

// The evidence rule does not keep a person from being classified as moving: walking at 1 m/s
// from where its track is born, it is moving within 10 cycles (0.5 s at 20 Hz), a few cycles
// after the speed test alone; and a person who stood still for a while and starts walking, too.
TEST_F(TrackerFixture, WalkingPersonBecomesMovingPromptlyWithTheEvidenceRule) {
  auto cycles_to_moving = [&](const TrackerParams& params, int standing_cycles) {
    reset(params);
    for (int k = 0; k < standing_cycles; ++k) cycle({square_at(-3.0, 0.5, 3)});
    for (int k = 0; k < 60; ++k) {
      cycle({square_at(-3.0 + 0.05 * k, 0.5, 3)});
      if (tracker_->tracks().size() == 1 && tracker_->tracks()[0].is_moving) return k;
    }
    return -1;
  };
  TrackerParams without = TrackerParams{};
  without.moving_min_displacement_m = 0.0;
  const int fast = cycles_to_moving(without, 0);
  const int with_rule = cycles_to_moving(TrackerParams{}, 0);
  std::printf("walking from birth: moving after %d cycles without the rule, %d with\n", fast,
              with_rule);
  ASSERT_GE(fast, 0);
  ASSERT_GE(with_rule, 0);
  EXPECT_LE(with_rule, 10);
  EXPECT_GE(with_rule, fast);
  const int from_standing = cycles_to_moving(TrackerParams{}, 100);
  std::printf("walking after 5 s standing: moving after %d cycles\n", from_standing);
  ASSERT_GE(from_standing, 0);
  EXPECT_LE(from_standing, 12);
}

// While the robot drives and turns, a static object stays static: the state, its covariance
// and the shape are moved into each new frame.
TEST_F(TrackerFixture, EgoMotionKeepsAStaticObjectStatic) {
  const double wx = 2.0;
  const double wy = 0.6;  // object in the world (= the first base frame)
  Pose2D T_world_base;
  std::uint64_t id = 0;
  for (int k = 0; k < 120; ++k) {
    const Pose2D step = k == 0 ? Pose2D{} : Pose2D{0.02, 0.0, 0.03};  // 0.4 m/s, 0.6 rad/s
    T_world_base = compose(T_world_base, step);
    const Pose2D T_base_world = inverse(T_world_base);
    const double c = std::cos(T_base_world.yaw_rad);
    const double s = std::sin(T_base_world.yaw_rad);
    const double bx = T_base_world.x_m + c * wx - s * wy;
    const double by = T_base_world.y_m + s * wx + c * wy;
    cycle({square_at(bx - 0.1, by - 0.1, 3)}, step);
    ASSERT_EQ(tracker_->tracks().size(), 1U) << "frame " << k;
    const Track& t = tracker_->tracks()[0];
    if (k == 0) id = t.id;
    EXPECT_EQ(t.id, id);
    EXPECT_FALSE(t.is_moving) << "frame " << k;
    if (k > 20) {
      EXPECT_LT(std::hypot(t.vx_mps, t.vy_mps), 0.3) << "frame " << k;
      EXPECT_NEAR(t.x_m, bx, 0.12);
      EXPECT_NEAR(t.y_m, by, 0.12);
    }
  }
}

// Life cycle: tentative, confirmed after confirm_hits (2) once seen for confirm_min_age_s (0.1 s:
// three 20 Hz cycles here), coasting when missed, deleted after
// coast_max_s; a tentative track missed tentative_max_misses (2) times in a row is deleted. Ids
// increase and are never reused.
TEST_F(TrackerFixture, LifeCycleAndIdsNeverReused) {
  std::set<std::uint64_t> ids;
  std::uint64_t last = 0;
  for (int round = 0; round < 3; ++round) {
    cycle({{20, 20, 21, 21}});
    ASSERT_EQ(tracker_->tracks().size(), 1U);
    EXPECT_EQ(tracker_->tracks()[0].state, TrackState::kTentative);
    const std::uint64_t id = tracker_->tracks()[0].id;
    EXPECT_GT(id, last);
    EXPECT_TRUE(ids.insert(id).second);
    last = id;
    cycle({{20, 20, 21, 21}});
    EXPECT_EQ(tracker_->tracks()[0].state, TrackState::kTentative) << "two hits in 0.05 s";
    cycle({{20, 20, 21, 21}});
    EXPECT_EQ(tracker_->tracks()[0].state, TrackState::kConfirmed);
    cycle({});
    EXPECT_EQ(tracker_->tracks()[0].state, TrackState::kCoasting);
    for (int k = 0; k < 19; ++k) cycle({});  // 1.0 s after the last measurement
    ASSERT_EQ(tracker_->tracks().size(), 1U) << "still within coast_max_s";
    cycle({});
    EXPECT_TRUE(tracker_->tracks().empty());
  }
  cycle({{20, 20, 21, 21}});
  cycle({});
  ASSERT_EQ(tracker_->tracks().size(), 1U) << "a tentative track survives one miss";
  EXPECT_EQ(tracker_->tracks()[0].state, TrackState::kTentative);
  cycle({});
  EXPECT_TRUE(tracker_->tracks().empty()) << "a tentative track missed twice is deleted";
  EXPECT_EQ(tracker_->counters().created, 4U);
  EXPECT_EQ(tracker_->counters().deleted, 4U);
}

double position_sigma_m(const Track& t) {
  Eigen::Matrix2d P;
  P << t.covariance[0], t.covariance[1], t.covariance[4], t.covariance[5];
  return std::sqrt(largest_eigenvalue(P));
}

// A standing object the sensors stop seeing (occluded, or a piece of furniture seen only now and
// then) coasts held in place, the model the Predictor holds it with: the robot drives past at
// 0.2 m/s, the track stays where the object is, stationary, and its position uncertainty does not
// grow with its velocity uncertainty while nobody measures it. It did: integrated by the
// constant-velocity model, the position sigma of a just-confirmed track grew from 0.08 to 0.55 m
// in 0.5 s, that of a long-seen one from 0.06 to 0.56 m in 1 s, and the predicted shape grew by
// two of them (docs/SAFETY.md, clutter: protective stops with nobody near). Only the first missed
// cycle is predicted with constant velocity: the prediction precedes the association.
TEST_F(TrackerFixture, CoastingStandingTrackIsHeldInPlaceWithoutGrowingUncertainty) {
  const GridGeometry geometry = GridGeometry::of(small_grid());
  for (const int seen : {3, 40}) {  // just confirmed (velocity unknown); converged
    SCOPED_TRACE(seen);
    reset(TrackerParams{});
    Predictor predictor(PredictionParams{}, geometry);
    const Pose2D step{0.01, 0.0, 0.0};  // 0.2 m/s forward
    double robot_x = 0.0;
    for (int k = 0; k < seen; ++k) {
      robot_x += 0.01;
      cycle({square_at(2.0 - robot_x, 1.5, 2)}, step);  // world-fixed at (2.0, 1.5)
    }
    ASSERT_EQ(tracker_->tracks().size(), 1U);
    const Track measured = tracker_->tracks()[0];
    ASSERT_EQ(measured.state, TrackState::kConfirmed);
    ASSERT_FALSE(measured.is_moving);
    double first_miss_sigma = 0.0;
    for (int k = 1; k <= 19; ++k) {  // within coast_max_s (1 s)
      robot_x += 0.01;
      cycle({}, step);
      ASSERT_EQ(tracker_->tracks().size(), 1U) << "miss " << k;
      const Track& t = tracker_->tracks()[0];
      EXPECT_EQ(t.state, TrackState::kCoasting);
      EXPECT_FALSE(t.is_moving) << "miss " << k;
      EXPECT_NEAR(t.x_m, measured.x_m - 0.01 * k, 0.03) << "held where the object is, miss " << k;
      EXPECT_NEAR(t.y_m, measured.y_m, 0.03) << "miss " << k;
      const double sigma = position_sigma_m(t);
      if (k == 1) first_miss_sigma = sigma;
      EXPECT_LE(sigma, first_miss_sigma + 0.005) << "miss " << k;
      EXPECT_LT(sigma, 0.15) << "miss " << k;
      predictor.predict(*tracker_);
      ASSERT_EQ(predictor.tracks().size(), 1U);
      EXPECT_LT(predictor.tracks()[0].steps.front().radius_m, 0.4) << "enlargement, miss " << k;
    }
  }
}

// A coasting standing track does not pick up a spurious velocity: when, after a gap, another
// object shows up 1 m away, that is a new track, not the old one having walked there (with the
// uncertainty grown by the constant-velocity model, the old track took it, jumped, and came out
// with a converged velocity and "moving": in clutter, 0.9 m/s at a piece of furniture).
TEST_F(TrackerFixture, CoastingStandingTrackGetsNoSpuriousVelocity) {
  for (int k = 0; k < 40; ++k) cycle({square_at(2.0, 1.5, 2)});
  ASSERT_EQ(tracker_->tracks().size(), 1U);
  const std::uint64_t id = tracker_->tracks()[0].id;
  ASSERT_FALSE(tracker_->tracks()[0].is_moving);
  for (int k = 0; k < 10; ++k) cycle({});
  for (int k = 0; k < 20; ++k) {
    cycle({square_at(3.0, 1.5, 2)});
    for (const Track& t : tracker_->tracks()) {
      EXPECT_FALSE(t.is_moving) << "track " << t.id << " cycle " << k;
      if (t.id == id) {
        EXPECT_LT(std::hypot(t.vx_mps, t.vy_mps), 0.3) << "cycle " << k;
        EXPECT_LT(std::abs(t.x_m - 2.1), 0.1) << "the old track stays at its object";
      }
    }
  }
}

// A walking person whose track is not classified moving yet (its moving evidence, 0.4 m from
// where it was born, is not complete: just born, or just out of a composite with the person
// beside them) but whose velocity has converged to a walk: hidden for a moment (occluded by the
// other person), the track coasts on its velocity while that is still converged, and the person
// is found again by the same track. Held in place like standing furniture, it stayed behind
// while the person walked on and re-association failed (walk_together: 55 more misses, one more
// ID switch). (Once coasting has grown the velocity uncertainty past "converged", it is held.)
TEST_F(TrackerFixture, CoastingTrackWithAWalkingVelocityCoastsOnIt) {
  const double v = 1.0;  // [m/s]; 0.05 m per cycle
  auto x_at = [&](int k) { return -2.0 + v * 0.05 * k; };
  int k = 0;
  for (; k < 8; ++k) cycle({square_at(x_at(k), 1.0, 3)});
  ASSERT_EQ(tracker_->tracks().size(), 1U);
  const Track seen = tracker_->tracks()[0];
  ASSERT_EQ(seen.state, TrackState::kConfirmed);
  ASSERT_TRUE(seen.velocity_converged);
  ASSERT_FALSE(seen.is_moving) << "the moving evidence is not complete yet";
  ASSERT_GT(seen.vx_mps, 0.6);
  double previous_x = seen.x_m;
  for (int miss = 1; miss <= 3; ++miss, ++k) {
    cycle({});
    ASSERT_EQ(tracker_->tracks().size(), 1U) << "miss " << miss;
    const Track& t = tracker_->tracks()[0];
    EXPECT_EQ(t.state, TrackState::kCoasting);
    EXPECT_FALSE(t.is_moving);
    EXPECT_NEAR(t.x_m, previous_x + seen.vx_mps * 0.05, 0.005) << "on its velocity, miss " << miss;
    EXPECT_NEAR(t.y_m, seen.y_m, 0.01) << "miss " << miss;
    previous_x = t.x_m;
  }
  for (int again = 0; again < 5; ++again, ++k) {
    cycle({square_at(x_at(k), 1.0, 3)});
    const Track* t = nearest(x_at(k) + 0.1, 1.1);
    ASSERT_NE(t, nullptr);
    EXPECT_EQ(t->id, seen.id) << "found again by the same track, cycle " << again;
    EXPECT_EQ(t->state, TrackState::kConfirmed) << "cycle " << again;
    EXPECT_EQ(tracker_->tracks().size(), 1U) << "cycle " << again;
  }
}

/// The fail-safe causes the safety policy raises for this cycle's overflows (the increments of
/// the tracker's counters from `before`), everything else being fine.
std::uint32_t overflow_causes(const TrackerCounters& before, const TrackerCounters& after) {
  SafetyPolicyInput in;
  in.overflows = {after.cluster_overflow - before.cluster_overflow,
                  after.overflow - before.overflow,
                  (after.hypothesis_overflow + after.overlap_overflow) -
                      (before.hypothesis_overflow + before.overlap_overflow),
                  after.candidate_overflow - before.candidate_overflow};
  // No sensors are given (that alone is a cause): only the overflow cause is asked about.
  return evaluate_safety_policy(SafetyPolicyParams{}, in, {}).causes & kCauseCapacityOverflow;
}

// More objects than max_tracks: the extra ones are counted as overflow every cycle, never a
// crash, and each such cycle is the fail-safe cause capacity_overflow (an object without a track
// is not decided on); too many extra hypotheses and candidates are counted and fail safe too.
TEST_F(TrackerFixture, OverflowIsCountedNeverACrash) {
  TrackerParams p;
  p.max_tracks = 3;
  p.tentative_max_misses = 1;  // the unassociated tentative tracks free their slots each cycle
  p.hypotheses.max_extra_hypotheses = 0;
  p.association.max_candidates = 1;
  reset(p);
  std::vector<Box> objects;
  for (int i = 0; i < 6; ++i) objects.push_back({10 + 10 * i, 10, 11 + 10 * i, 11});
  for (int k = 0; k < 10; ++k) {
    const TrackerCounters before = tracker_->counters();
    cycle(objects);
    EXPECT_EQ(overflow_causes(before, tracker_->counters()) & kCauseCapacityOverflow,
              kCauseCapacityOverflow)
        << "cycle " << k;
  }
  EXPECT_EQ(tracker_->tracks().size(), 3U);
  EXPECT_EQ(tracker_->counters().overflow, 30U);  // 3 objects without a slot, 10 cycles
  EXPECT_GT(tracker_->counters().candidate_overflow, 0U);
  // A composite that does not fit max_extra_hypotheses is counted, in the cycle it happens.
  reset(p);
  for (int k = 0; k < 3; ++k) {
    const TrackerCounters before = tracker_->counters();
    cycle({{50, 50, 56, 51}});
    EXPECT_EQ(overflow_causes(before, tracker_->counters()), 0U) << "cycle " << k;
  }
  const TrackerCounters before = tracker_->counters();
  cycle({{50, 50, 51, 51}, {55, 50, 56, 51}});
  EXPECT_EQ(tracker_->counters().hypothesis_overflow, 1U);
  EXPECT_EQ(overflow_causes(before, tracker_->counters()), kCauseCapacityOverflow);
}

// The shipped defaults hold 1000 objects: clusters, tracks and predicted tracks.
TEST(TrackerDefaults, CapacitiesHoldAThousandObjects) {
  EXPECT_GE(ClusteringParams{}.max_clusters, 1000);
  EXPECT_GE(TrackerParams{}.max_tracks, 1000);
  EXPECT_GE(PredictionParams{}.max_tracks, 1000);
}

// A stamp that repeats or goes backwards is skipped and counted (never a dt <= 0), the robot
// motion of the skipped cycle is applied with the next one, and a clock that stays behind is
// taken as the new time base after max_skipped_stamps skips.
TEST_F(TrackerFixture, TimestampGoingBackwardsIsSkipped) {
  // A static object 2 m ahead while the robot drives 0.1 m (one cell) per cycle.
  auto object = [&](double robot_x) { return square_at(2.3 - robot_x, 0.3, 2); };
  double robot_x = 0.0;
  for (int k = 0; k < 10; ++k) {
    robot_x += k == 0 ? 0.0 : 0.1;
    cycle({object(robot_x)}, Pose2D{k == 0 ? 0.0 : 0.1, 0.0, 0.0});
  }
  ASSERT_EQ(tracker_->tracks().size(), 1U);
  const Track before = tracker_->tracks()[0];
  // Same stamp, then an earlier one: skipped; the robot went on driving meanwhile.
  robot_x += 0.1;
  fill({object(robot_x)});
  tracker_->update(clustering_, now_, Pose2D{0.1, 0.0, 0.0}, &grid_);
  robot_x += 0.1;
  fill({object(robot_x)});
  tracker_->update(clustering_, now_ - kCycleNs, Pose2D{0.1, 0.0, 0.0}, &grid_);
  EXPECT_EQ(tracker_->counters().skipped_stamps, 2U);
  EXPECT_EQ(tracker_->tracks()[0].hits, before.hits);
  EXPECT_EQ(tracker_->tracks()[0].x_m, before.x_m);
  // The next good stamp applies all 0.3 m of motion: the object is where it is predicted.
  robot_x += 0.1;
  cycle({object(robot_x)}, Pose2D{0.1, 0.0, 0.0}, 3 * kCycleNs);
  ASSERT_EQ(tracker_->tracks().size(), 1U);
  EXPECT_EQ(tracker_->tracks()[0].id, before.id);
  EXPECT_EQ(tracker_->tracks()[0].hits, before.hits + 1);
  EXPECT_LT(std::hypot(tracker_->tracks()[0].vx_mps, tracker_->tracks()[0].vy_mps), 0.1);

  // The clock jumps back for good: after max_skipped_stamps skips, tracking resumes.
  const MonoTimeNs back = now_ - 100 * kCycleNs;
  const std::uint64_t skipped = tracker_->counters().skipped_stamps;
  for (int k = 0; k <= tracker_->params().max_skipped_stamps; ++k) {
    fill({object(robot_x)});
    tracker_->update(clustering_, back, Pose2D{}, &grid_);
  }
  EXPECT_EQ(tracker_->counters().skipped_stamps,
            skipped + static_cast<std::uint64_t>(tracker_->params().max_skipped_stamps));
  EXPECT_EQ(tracker_->counters().stamp_resyncs, 1U);
  now_ = back;
  for (int k = 0; k < 5; ++k) cycle({object(robot_x)});
  ASSERT_EQ(tracker_->tracks().size(), 1U);
  EXPECT_EQ(tracker_->tracks()[0].id, before.id);
  EXPECT_EQ(tracker_->tracks()[0].state, TrackState::kConfirmed);
}

// An odometry jump beyond the plausibility bound (or a non-finite one) is not applied: the
// tracks' velocities are reset and counted, ids kept, and the velocity converges again.
TEST_F(TrackerFixture, OdometryJumpResetsTheVelocity) {
  int k = 0;
  auto walk = [&](Pose2D motion) { cycle({square_at(-3.0 + 0.05 * k++, 0.5, 2)}, motion); };
  for (int i = 0; i < 40; ++i) walk({});
  ASSERT_EQ(tracker_->tracks().size(), 1U);
  const std::uint64_t id = tracker_->tracks()[0].id;
  ASSERT_TRUE(tracker_->tracks()[0].velocity_converged);
  walk(Pose2D{5.0, 0.0, 0.0});  // 100 m/s: a glitch
  EXPECT_EQ(tracker_->counters().odometry_resets, 1U);
  ASSERT_EQ(tracker_->tracks().size(), 1U);
  EXPECT_EQ(tracker_->tracks()[0].id, id);
  EXPECT_FALSE(tracker_->tracks()[0].velocity_converged);
  EXPECT_LT(std::abs(tracker_->tracks()[0].vx_mps), 0.8);
  walk(Pose2D{std::numeric_limits<double>::quiet_NaN(), 0.0, 0.0});
  EXPECT_EQ(tracker_->counters().odometry_resets, 2U);
  for (const double v : tracker_->tracks()[0].covariance) EXPECT_TRUE(std::isfinite(v));
  EXPECT_TRUE(std::isfinite(tracker_->tracks()[0].x_m));
  for (int i = 0; i < 40; ++i) walk({});
  ASSERT_EQ(tracker_->tracks().size(), 1U);
  EXPECT_EQ(tracker_->tracks()[0].id, id);
  EXPECT_TRUE(tracker_->tracks()[0].velocity_converged);
  EXPECT_NEAR(tracker_->tracks()[0].vx_mps, 1.0, 0.15);
}

// The covariance of every output track stays symmetric positive definite.
TEST_F(TrackerFixture, OutputCovarianceIsSymmetricPositiveDefinite) {
  for (int k = 0; k < 100; ++k) {
    cycle({square_at(-3.0 + 0.05 * k, 0.5, 2), {20, 20, 23, 22}}, Pose2D{0.01, 0.0, 0.01});
    for (const Track& t : tracker_->tracks()) {
      CvMatrix P;
      for (int r = 0; r < 4; ++r) {
        for (int c = 0; c < 4; ++c) P(r, c) = t.covariance[static_cast<std::size_t>(4 * r + c)];
      }
      ASSERT_TRUE(is_symmetric_positive_definite(P)) << P;
    }
  }
}

// The shape-alignment hook is called once per associated pair with the track's shapes, and its
// position is what the filter is updated with.
TEST_F(TrackerFixture, ShapeAlignerRefinesTheMeasuredPosition) {
  struct ShiftingAligner final : ShapeAligner {
    ShapeAlignmentResult align(const ShapeAlignmentQuery& q) override {
      ++calls;
      last_measured = q.measured_cells.size();
      last_predicted = q.predicted_cells.size();
      last_previous = q.previous_cells.size();
      return {true, q.centroid + Eigen::Vector2d(0.3, 0.0), 1e-6};
    }
    int calls{0};
    std::size_t last_measured{0};
    std::size_t last_predicted{0};
    std::size_t last_previous{0};
  } aligner;
  tracker_->set_shape_aligner(&aligner);
  for (int k = 0; k < 20; ++k) cycle({{30, 30, 32, 31}});
  EXPECT_EQ(aligner.calls, 19);  // not for the new track's first cycle
  EXPECT_EQ(aligner.last_measured, 6U);
  EXPECT_EQ(aligner.last_predicted, 6U);
  EXPECT_EQ(aligner.last_previous, 6U);
  EXPECT_EQ(tracker_->counters().aligned, 19U);
  const double cx = geometry_.center_x(31);
  EXPECT_NEAR(tracker_->tracks()[0].x_m, cx + 0.3, 0.01);
  tracker_->set_shape_aligner(nullptr);
  for (int k = 0; k < 40; ++k) cycle({{30, 30, 32, 31}});
  EXPECT_NEAR(tracker_->tracks()[0].x_m, cx, 0.02);
}

// Two feet seen apart from the first cycle on start one track (birth grouping); the two feet
// of a walking person that became two tracks are merged into one after duplicate_merge_cycles.
TEST_F(TrackerFixture, FeetStartOneTrackAndDuplicatesAreMerged) {
  cycle({{50, 50, 51, 51}, {54, 50, 55, 51}});
  EXPECT_EQ(tracker_->tracks().size(), 1U);
  EXPECT_EQ(tracker_->footprint(tracker_->tracks()[0]).size(), 8U);

  TrackerParams p;
  p.birth_group_radius_m = 0.0;
  p.fragment_gap_m = 0.0;
  reset(p);
  for (int k = 0; k < 60; ++k) {
    const int x = 20 + k / 2;  // 1 m/s, feet side by side 0.3 m apart
    cycle({{x, 50, x + 1, 51}, {x, 54, x + 1, 55}});
  }
  EXPECT_EQ(tracker_->tracks().size(), 1U);
  EXPECT_GE(tracker_->counters().duplicates_merged, 1U);
  p.duplicate_merge_cycles = 0;
  reset(p);
  for (int k = 0; k < 60; ++k) {
    const int x = 20 + k / 2;
    cycle({{x, 50, x + 1, 51}, {x, 54, x + 1, 55}});
  }
  EXPECT_EQ(tracker_->tracks().size(), 2U);
}

// The two legs of a person who stands still, seen as two tracks (born apart: one leg was hidden
// at first), become one track: side by side with the same velocity for duplicate_merge_cycles,
// moving or not. Before, only pairs of which one moved were merged, so a standing person kept
// two ids (two tracks on one label) for as long as they stood.
TEST_F(TrackerFixture, StandingLegsBornApartBecomeOneTrack) {
  TrackerParams p;
  p.birth_group_radius_m = 0.0;  // born as two tracks
  p.fragment_gap_m = 0.0;
  reset(p);
  for (int k = 0; k < 60; ++k) cycle({{40, 50, 41, 51}, {40, 54, 41, 55}});  // 0.2 m gap
  ASSERT_EQ(tracker_->tracks().size(), 1U);
  EXPECT_GE(tracker_->counters().duplicates_merged, 1U);
  EXPECT_EQ(tracker_->footprint(tracker_->tracks()[0]).size(), 8U);  // both legs' cells
  p.duplicate_merge_cycles = 0;
  reset(p);
  for (int k = 0; k < 60; ++k) cycle({{40, 50, 41, 51}, {40, 54, 41, 55}});
  EXPECT_EQ(tracker_->tracks().size(), 2U);
}

// A walker hidden for half a second who reappears 0.8 m off the constant-velocity prediction
// (it turned while hidden) keeps the id, and no second track is born beside the coasting one
// (a ghost): a coasting walker's grown uncertainty keeps it within the association gate.
TEST_F(TrackerFixture, HiddenWalkerReappearingOffItsPredictionKeepsTheIdWithoutAGhost) {
  double x = -3.0;
  for (int k = 0; k < 30; ++k, x += 0.05) cycle({square_at(x, 0.0, 2)});  // 1 m/s along +x
  ASSERT_EQ(tracker_->tracks().size(), 1U);
  ASSERT_TRUE(tracker_->tracks()[0].is_moving);
  const std::uint64_t id = tracker_->tracks()[0].id;
  for (int k = 0; k < 10; ++k, x += 0.05) cycle({});
  std::set<std::uint64_t> ids;
  for (int k = 0; k < 10; ++k, x += 0.05) {
    cycle({square_at(x, 0.8, 2)});
    for (const Track& t : tracker_->tracks()) ids.insert(t.id);
  }
  EXPECT_EQ(ids, std::set<std::uint64_t>{id});
}

// A wall seen over a stretch while the robot passes it: its visible part grows at one end and
// shrinks at the other, so the shape's centroid slides along it at the robot's speed. That is no
// evidence of motion (on a real recording walls were flagged moving in 220 frames); only the
// motion across a straight edge counts. A bar that really moves across itself is moving.
TEST_F(TrackerFixture, AWallWhoseVisiblePartSlidesAlongItIsNotMovingButABarMovingAcrossIs) {
  auto run = [&](double straight_edge_sigma_m) {
    TrackerParams p;
    p.straight_edge_sigma_m = straight_edge_sigma_m;
    reset(p);
    int moving_cycles = 0;
    for (int k = 0; k < 80; ++k) {
      const int x0 = 10 + k / 2;  // 1 m/s along the wall, 1.5 m of it visible
      cycle({{x0, 60, x0 + 14, 60}});
      for (const Track& t : tracker_->tracks()) moving_cycles += t.is_moving ? 1 : 0;
    }
    return moving_cycles;
  };
  EXPECT_EQ(run(TrackerParams{}.straight_edge_sigma_m), 0);
  EXPECT_GT(run(0.0), 0) << "without the rule the sliding wall is classified moving";

  reset(TrackerParams{});
  bool moving = false;
  for (int k = 0; k < 40; ++k) {
    const int y = 20 + k / 2;  // 1 m/s across its long axis
    cycle({{30, y, 44, y}});
    moving = moving || (tracker_->tracks().size() == 1 && tracker_->tracks()[0].is_moving);
  }
  EXPECT_TRUE(moving);
}

// Every parameter is described to the archive (YAML, validation, parameter table), and every
// default lies within its documented bounds.
/// Visits a Params struct: counts fields and nested structs, collects defaults outside bounds.
struct BoundsChecker {
  int fields{0};
  int nested_structs{0};
  std::vector<std::string> outside;
  template <typename T>
  void operator()(const char* key, T& field, const Bounds& bounds, const char* description) {
    ++fields;
    EXPECT_NE(std::string(description), "") << key;
    if constexpr (std::is_arithmetic_v<T> && !std::is_same_v<T, bool>) {
      if (!bounds.contains(static_cast<double>(field))) outside.emplace_back(key);
    }
  }
  template <typename Sub>
  void nested(const char*, Sub& sub) {
    ++nested_structs;
    sub.serialize(*this);
  }
};

TEST(TrackerParams, DefaultsLieWithinTheirBounds) {
  BoundsChecker checker;
  TrackerParams p;
  p.serialize(checker);
  EXPECT_EQ(checker.nested_structs, 4);
  EXPECT_EQ(checker.fields, 53);
  EXPECT_TRUE(checker.outside.empty()) << (checker.outside.empty() ? "" : checker.outside[0]);
}

}  // namespace
}  // namespace safetrack
