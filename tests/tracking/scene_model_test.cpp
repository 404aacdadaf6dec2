// The scene flags (scene_model.hpp) through the real Tracker: a world-fixed scene of points seen
// from a robot whose motion is known to the tracker by (possibly drifting) odometry.
#include "safetrack/core/scene_model.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <set>
#include <utility>
#include <vector>

#include "safetrack/core/pose2d.hpp"
#include "safetrack/core/tracker.hpp"

namespace safetrack {
namespace {

constexpr MonoTimeNs kCycleNs = 50'000'000;  // 20 Hz
constexpr double kDt = 1e-9 * kCycleNs;

struct WorldPoint {
  double x, y;
};

/// Points of a straight wall from (x0, y) to (x1, y), 2.5 cm apart, without the gaps.
std::vector<WorldPoint> wall(double x0, double x1, double y, const std::vector<double>& gaps,
                             double gap_width) {
  std::vector<WorldPoint> out;
  for (double x = x0; x <= x1; x += 0.025) {
    bool in_gap = false;
    for (const double g : gaps) in_gap = in_gap || (x > g && x < g + gap_width);
    if (!in_gap) out.push_back({x, y});
  }
  return out;
}

/// A round object (post, leg pair) of radius r at (x, y), as the outline a lidar sees.
std::vector<WorldPoint> disc(double x, double y, double r) {
  std::vector<WorldPoint> out;
  for (int k = 0; k < 24; ++k) {
    const double a = 2.0 * std::numbers::pi * k / 24.0;
    out.push_back({x + r * std::cos(a), y + r * std::sin(a)});
  }
  return out;
}

class SceneFixture : public ::testing::Test {
 protected:
  SceneFixture() : grid_(GridParams{}), clustering_(ClusteringParams{}, grid_.cells_per_side()) {
    reset(TrackerParams{});
  }

  void reset(const TrackerParams& params) {
    tracker_.emplace(params, ClusteringParams{}.max_clusters,
                     grid_.cells_per_side() * grid_.cells_per_side(), GridParams{});
    now_ = 1'000'000'000;
    t_ = 0.0;
    pose_ = Pose2D{};
    odom_ = Pose2D{};
  }

  /// One cycle: the robot moves by `twist` for one period (odometry reports the motion scaled
  /// by 1 + odometry_scale_error, translation and rotation); the world points within
  /// `range_m` of the robot are seen.
  void cycle(const std::vector<WorldPoint>& world, Twist2D twist = {}, double range_m = 50.0,
             const std::vector<WorldPoint>& occluders = {}, double occluder_radius_m = 0.0) {
    const Pose2D true_motion{twist.vx_mps * kDt, twist.vy_mps * kDt, twist.wz_radps * kDt};
    pose_ = compose(pose_, true_motion);
    const double k = 1.0 + odometry_scale_error;
    const Pose2D reported{k * true_motion.x_m, k * true_motion.y_m, k * true_motion.yaw_rad};
    const Pose2D T_base_world = inverse(pose_);
    const double c = std::cos(T_base_world.yaw_rad);
    const double s = std::sin(T_base_world.yaw_rad);
    std::vector<ObstaclePoint> pts;
    for (const WorldPoint& p : world) {
      const double bx = T_base_world.x_m + c * p.x - s * p.y;
      const double by = T_base_world.y_m + s * p.x + c * p.y;
      if (std::hypot(bx, by) > range_m || hidden(p, occluders, occluder_radius_m)) continue;
      pts.push_back({static_cast<float>(bx), static_cast<float>(by), 0.3F});
    }
    grid_.clear();
    grid_.insert(0, pts);
    clustering_.run(grid_);
    now_ += kCycleNs;
    t_ += kDt;
    tracker_->update(clustering_, now_, reported, &grid_);
  }

  /// Whether the ray from the robot to `p` passes through a disc (centre, radius) before `p`.
  bool hidden(const WorldPoint& p, const std::vector<WorldPoint>& centres, double radius) const {
    const double rx = pose_.x_m;
    const double ry = pose_.y_m;
    const double dx = p.x - rx;
    const double dy = p.y - ry;
    const double len2 = dx * dx + dy * dy;
    for (const WorldPoint& c : centres) {
      const double u = ((c.x - rx) * dx + (c.y - ry) * dy) / len2;
      if (u <= 0.0 || u >= 1.0 || std::hypot(p.x - c.x, p.y - c.y) <= radius + 1e-9) continue;
      if (std::hypot(rx + u * dx - c.x, ry + u * dy - c.y) < radius) return true;
    }
    return false;
  }

  /// World x range of a track's footprint (the robot drives along the world x axis).
  std::pair<double, double> footprint_world_x(const Track& t) const {
    const GridGeometry g = GridGeometry::of(GridParams{});
    double lo = std::numeric_limits<double>::infinity();
    double hi = -lo;
    for (const GridCell& c : tracker_->footprint(t)) {
      lo = std::min(lo, pose_.x_m + g.center_x(c.ix));
      hi = std::max(hi, pose_.x_m + g.center_x(c.ix));
    }
    return {lo, hi};
  }

  /// The non-tentative track nearest the world point (x, y) within 0.5 m, or nullptr.
  const Track* near_world(double x, double y) const {
    const Pose2D T_base_world = inverse(pose_);
    const double c = std::cos(T_base_world.yaw_rad);
    const double s = std::sin(T_base_world.yaw_rad);
    const double bx = T_base_world.x_m + c * x - s * y;
    const double by = T_base_world.y_m + s * x + c * y;
    const Track* best = nullptr;
    double best_d = 0.5;
    for (const Track& t : tracker_->tracks()) {
      if (t.state == TrackState::kTentative) continue;
      const double d = std::hypot(t.x_m - bx, t.y_m - by);
      if (d < best_d) {
        best_d = d;
        best = &t;
      }
    }
    return best;
  }

  /// World x of a track (the robot drives along the world x axis without turning).
  double world_x(const Track& t) const { return pose_.x_m + t.x_m; }

  FusionGrid grid_;
  Clustering clustering_;
  std::optional<Tracker> tracker_;
  MonoTimeNs now_{0};
  double t_{0.0};
  Pose2D pose_;
  Pose2D odom_;
  double odometry_scale_error{0.0};
};

// A wall 2 m beside a robot driving past it at 0.5 m/s, seen within 4 m (parts come into view
// and leave it), behind two pillars whose shadows sweep along it and split it into several
// clusters and tracks. Before the configured time nothing is background; after it, every track
// whose footprint lies on the part of the wall seen for longer is static_background, not
// dynamic_candidate, and they all share the id of the oldest of them; a track on a part that
// came into view less than the configured time ago is not background yet.
TEST_F(SceneFixture, WallSeenFromAMovingRobotIsOneBackgroundStructure) {
  const SceneParams scene = TrackerParams{}.scene;
  auto points = wall(-7.0, 7.0, 2.0, {}, 0.0);
  const std::vector<WorldPoint> pillars{{-1.0, 1.1}, {2.0, 1.1}};
  for (const WorldPoint& c : pillars) {
    const auto d = disc(c.x, c.y, 0.1);
    points.insert(points.end(), d.begin(), d.end());
  }
  const Twist2D drive{0.5, 0.0, 0.0};
  const double range = 4.0;  // wall points within |x - robot x| <= 3.46 m
  pose_ = Pose2D{-3.0, 0.0, 0.0};
  std::set<std::uint64_t> wall_tracks;
  while (t_ < scene.background_min_age_s - 0.5) {
    cycle(points, drive, range, pillars, 0.1);
    for (const Track& t : tracker_->tracks()) {
      EXPECT_FALSE(t.static_background) << "track " << t.id << " at t = " << t_;
      EXPECT_EQ(t.structure_id, 0U);
    }
  }
  while (t_ < 12.0) cycle(points, drive, range, pillars, 0.1);
  // At t = 12 s the robot is at x = 3: wall x in [-0.46, 6.46] is in view, x up to 3.96 since
  // t = 7 s or earlier (long-lived), x beyond since later.
  int wall_background = 0;
  std::uint64_t structure = 0;
  std::uint64_t oldest = std::numeric_limits<std::uint64_t>::max();
  std::set<std::uint64_t> pillar_structures;
  for (const Track& t : tracker_->tracks()) {
    if (t.state == TrackState::kTentative) continue;
    const auto [lo, hi] = footprint_world_x(t);
    std::printf("track %llu footprint x [%.2f, %.2f] y %.2f bg %d dyn %d structure %llu\n",
                static_cast<unsigned long long>(t.id), lo, hi, t.y_m, t.static_background,
                t.dynamic_candidate, static_cast<unsigned long long>(t.structure_id));
    if (std::abs(t.y_m - 1.1) < 0.2) {  // a pillar: its own structure
      EXPECT_TRUE(t.static_background) << "track " << t.id;
      pillar_structures.insert(t.structure_id);
      continue;
    }
    ASSERT_LT(std::abs(t.y_m - 2.0), 0.3) << "only the wall and the pillars are there";
    if (hi < 3.6) {  // entirely on the long-lived part
      EXPECT_TRUE(t.static_background) << "track " << t.id;
    }
    if (lo > 4.4) {  // entirely on the part seen for less than background_min_age_s
      EXPECT_FALSE(t.static_background) << "track " << t.id;
    }
    if (!t.static_background) continue;
    ++wall_background;
    EXPECT_FALSE(t.dynamic_candidate) << "track " << t.id;
    EXPECT_NE(t.structure_id, 0U);
    if (structure == 0) structure = t.structure_id;
    EXPECT_EQ(t.structure_id, structure) << "track " << t.id;
    oldest = std::min(oldest, t.id);
  }
  std::printf("wall: %d background tracks, structure %llu\n", wall_background,
              static_cast<unsigned long long>(structure));
  EXPECT_GE(wall_background, 2) << "the shadows split the wall into several tracks";
  EXPECT_EQ(structure, oldest) << "the structure carries its oldest track's id";
  EXPECT_EQ(pillar_structures.size(), 2U);
  EXPECT_EQ(pillar_structures.count(structure), 0U) << "0.9 m from the wall: not one structure";
}

// A person walking at 1 m/s past a driving robot is dynamic_candidate from its first confirmed
// cycle on (person-sized, on new ground) and never static_background. A person who first stands
// still long enough to become background is dynamic_candidate again within a second of walking,
// under the same id, and never background again.
TEST_F(SceneFixture, WalkerIsDynamicCandidateFromItsFirstMoves) {
  const Twist2D drive{0.3, 0.0, 0.0};
  int confirmed = 0;
  for (int k = 0; k < 100; ++k) {
    const double x = -2.0 + 1.0 * t_;
    cycle(disc(x, 1.5, 0.15), drive);
    const Track* t = near_world(-2.0 + 1.0 * t_, 1.5);
    if (t == nullptr) continue;
    ++confirmed;
    EXPECT_TRUE(t->dynamic_candidate) << "at t = " << t_;
    EXPECT_FALSE(t->static_background) << "at t = " << t_;
  }
  EXPECT_GT(confirmed, 90);

  reset(TrackerParams{});
  const double stand_s = TrackerParams{}.scene.background_min_age_s + 2.0;
  while (t_ < stand_s) cycle(disc(1.0, 1.0, 0.15));
  const Track* standing = near_world(1.0, 1.0);
  ASSERT_NE(standing, nullptr);
  EXPECT_TRUE(standing->static_background);
  EXPECT_FALSE(standing->dynamic_candidate);
  const std::uint64_t id = standing->id;
  double first_candidate_s = -1.0;
  while (t_ < stand_s + 4.0) {
    const double walked = 1.0 * (t_ + kDt - stand_s);
    cycle(disc(1.0 + walked, 1.0, 0.15));
    const Track* t = near_world(1.0 + walked, 1.0);
    ASSERT_NE(t, nullptr) << "at t = " << t_;
    EXPECT_EQ(t->id, id);
    if (t->dynamic_candidate && first_candidate_s < 0.0) first_candidate_s = t_ - stand_s;
    if (first_candidate_s >= 0.0) {
      EXPECT_TRUE(t->dynamic_candidate) << "at t = " << t_;
      EXPECT_FALSE(t->static_background) << "at t = " << t_;
    }
  }
  std::printf("standing person walks: dynamic_candidate after %.2f s\n", first_candidate_s);
  EXPECT_GE(first_candidate_s, 0.0);
  EXPECT_LT(first_candidate_s, 1.0);
}

// A person-sized static post, seen from a robot driving by, is dynamic_candidate until it has
// been occupied for background_min_age_s, then static_background and not dynamic_candidate.
TEST_F(SceneFixture, PersonSizedPostIsCandidateUntilItBecomesBackground) {
  const double age = TrackerParams{}.scene.background_min_age_s;
  const Twist2D drive{0.2, 0.0, 0.0};
  int before = 0;
  int after = 0;
  while (t_ < age + 10.0) {
    cycle(disc(2.0, 1.0, 0.1), drive);
    const Track* t = near_world(2.0, 1.0);
    if (t == nullptr) continue;
    if (t_ < age - 0.2) {
      ++before;
      EXPECT_TRUE(t->dynamic_candidate) << "at t = " << t_;
      EXPECT_FALSE(t->static_background) << "at t = " << t_;
    } else if (t_ > age + 0.3) {
      ++after;
      EXPECT_FALSE(t->dynamic_candidate) << "at t = " << t_;
      EXPECT_TRUE(t->static_background) << "at t = " << t_;
      EXPECT_EQ(t->structure_id, t->id) << "alone: its own structure";
    }
  }
  EXPECT_GT(before, 80);
  EXPECT_GT(after, 180);
}

// A wall seen at a grazing angle is hit sparsely: clusters and tracks of one or two cells, each
// person-sized. They are not dynamic candidates (the object their cells form in the map, gaps up
// to structure_gap_m, is a wall), while an isolated post of the same size is.
TEST_F(SceneFixture, SparseWallFragmentsAreNotPersonSized) {
  std::vector<WorldPoint> points;
  for (double x = -3.0; x <= 3.0; x += 0.25) points.push_back({x, 3.0});
  points.push_back({1.0, -1.5});  // the post: one cell
  std::set<std::uint64_t> fragments;
  int post_cycles = 0;
  for (int k = 0; k < 60; ++k) {  // 3 s: nothing is background yet
    cycle(points);
    for (const Track& t : tracker_->tracks()) {
      if (t.state == TrackState::kTentative) continue;
      EXPECT_FALSE(t.static_background);
      if (std::abs(t.y_m - 3.0) < 0.2) {
        fragments.insert(t.id);
        EXPECT_LE(tracker_->footprint(t).size(), 6U) << "a person-sized track";
        EXPECT_FALSE(t.dynamic_candidate) << "fragment " << t.id << " at x " << t.x_m;
      } else {
        ++post_cycles;
        EXPECT_TRUE(t.dynamic_candidate) << "the post, at t = " << t_;
      }
    }
  }
  EXPECT_GE(fragments.size(), 5U) << "the wall is several small tracks";
  EXPECT_GT(post_cycles, 50);
}

// A static post seen while the robot drives a circle for 60 s with odometry 3 % off in
// translation and rotation (the post drifts by about 1 m in the odometry frame over the run, by
// 4 cm within the moved window):
// it never "has moved". Background is switched off here (min age beyond the run), so only the
// windowed displacement protects it; measured from its first position instead (a window as long
// as the run), the same drift does make it "moved": the drift in the test is real.
TEST_F(SceneFixture, StaticObjectUnderSlowOdometryDriftHasNotMoved) {
  auto run = [&](double window_s) {
    TrackerParams p;
    p.scene.background_min_age_s = 1000.0;
    p.scene.moved_window_s = window_s;
    reset(p);
    odometry_scale_error = 0.03;
    const Twist2D circle{0.5, 0.0, 0.2};  // radius 2.5 m around (0, 2.5)
    std::uint64_t id = 0;
    bool moved = false;
    bool kept_id = true;
    while (t_ < 60.0) {
      cycle(disc(3.0, 2.5, 0.1), circle);
      const Track* t = near_world(3.0, 2.5);
      if (t == nullptr) continue;
      if (id == 0) id = t->id;
      kept_id = kept_id && t->id == id;
      moved = moved || tracker_->scene().has_moved(t->id);
    }
    EXPECT_TRUE(kept_id);
    return moved;
  };
  EXPECT_FALSE(run(TrackerParams{}.scene.moved_window_s));
  EXPECT_TRUE(run(60.0)) << "the drift of the test reaches moved_distance_m over the run";
}

// The flags belong to the track id: tracks born and deleted around it (noise blobs that live
// one cycle), a coasting gap and the tracker's compaction of its track list keep a background
// post background under its id; a wall part whose track was deleted while hidden comes back as
// a new track that is background at once (the map remembers the cells) and joins the structure
// of the oldest wall track.
TEST_F(SceneFixture, FlagsSurviveTrackManagement) {
  const double age = TrackerParams{}.scene.background_min_age_s;
  const auto left = wall(-3.0, -1.0, 3.0, {}, 0.0);
  const auto right = wall(-0.75, 1.0, 3.0, {}, 0.0);  // 0.25 m gap: one structure
  const auto post = disc(2.0, -1.0, 0.1);
  auto scene = [&](bool with_right, bool with_post, int noise) {
    std::vector<WorldPoint> w = left;
    if (with_right) w.insert(w.end(), right.begin(), right.end());
    if (with_post) w.insert(w.end(), post.begin(), post.end());
    if (noise % 3 == 0) w.push_back({-2.0 + 0.3 * (noise % 7), -2.0});  // one-cycle blobs
    return w;
  };
  int k = 0;
  while (t_ < age + 2.0) cycle(scene(true, true, k++));
  const Track* p = near_world(2.0, -1.0);
  const Track* l = near_world(-2.0, 3.0);
  const Track* r = near_world(0.125, 3.0);
  ASSERT_NE(p, nullptr);
  ASSERT_NE(l, nullptr);
  ASSERT_NE(r, nullptr);
  const std::uint64_t post_id = p->id;
  ASSERT_TRUE(p->static_background);
  ASSERT_TRUE(l->static_background);
  ASSERT_TRUE(r->static_background);
  ASSERT_NE(l->id, r->id) << "the gap splits the wall into two tracks";
  const std::uint64_t structure = std::min(l->id, r->id);
  EXPECT_EQ(l->structure_id, structure);
  EXPECT_EQ(r->structure_id, structure);
  const std::uint64_t left_id = l->id;
  const std::uint64_t right_id = r->id;

  // The post is hidden for 0.3 s (coasting), the right wall part for 1.5 s (its track is
  // deleted after coast_max_s = 1 s; the map keeps its cells for occupancy_gap_s = 2 s).
  for (int j = 0; j < 30; ++j) {
    cycle(scene(j >= 30, j >= 6, k++));
    for (const Track& t : tracker_->tracks()) {
      if (t.id == post_id) {
        EXPECT_TRUE(t.static_background) << "cycle " << j;
        EXPECT_FALSE(t.dynamic_candidate) << "cycle " << j;
      }
    }
  }
  cycle(scene(true, true, k++));
  cycle(scene(true, true, k++));
  p = near_world(2.0, -1.0);
  ASSERT_NE(p, nullptr);
  EXPECT_EQ(p->id, post_id);
  EXPECT_TRUE(p->static_background);
  // The reborn right part (tentative until confirm_hits: look at every track there).
  bool found = false;
  for (const Track& t : tracker_->tracks()) {
    const double bx = t.x_m;  // the robot stands at the world origin
    if (std::abs(t.y_m - 3.0) > 0.3 || bx < -0.7) continue;
    found = true;
    EXPECT_NE(t.id, right_id) << "deleted while hidden";
    EXPECT_TRUE(t.static_background);
    EXPECT_FALSE(t.dynamic_candidate);
    EXPECT_EQ(t.structure_id, left_id) << "the oldest part left is the left one";
  }
  EXPECT_TRUE(found);
  l = near_world(-2.0, 3.0);
  ASSERT_NE(l, nullptr);
  EXPECT_EQ(l->id, left_id);
  EXPECT_EQ(l->structure_id, left_id);
}

}  // namespace
}  // namespace safetrack
