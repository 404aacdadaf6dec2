// The tracker on the simulated robot: two corner lidars, the simulator's ground truth, and the
// counting allocator.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <map>
#include <numbers>
#include <string>
#include <utility>
#include <vector>

#include "alloc_counter.hpp"
#include "safetrack/core/clustering.hpp"
#include "safetrack/core/fusion_grid.hpp"
#include "safetrack/core/pose2d.hpp"
#include "safetrack/core/tracker.hpp"
#include "safetrack/drivers/sim/sim_lidar.hpp"

namespace safetrack {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr MonoTimeNs kCycleNs = 50'000'000;  // 20 Hz

/// Grid, clustering and tracker fed by the two simulated corner lidars of the robot.
class SimulatedTracking {
 public:
  SimulatedTracking(const char* scenario, const TrackerParams& params)
      : world_(sim::SimWorld::from_scenario(scenario).value()),
        front_(world_, {0.4, 0.3, 0.2, kPi / 4}, sim::SimLidarParams{}, 0, 1),
        rear_(world_, {-0.4, -0.3, 0.2, -3 * kPi / 4}, sim::SimLidarParams{}, 0, 2),
        grid_(GridParams{}),
        clustering_(ClusteringParams{}, grid_.cells_per_side()),
        tracker_(params, ClusteringParams{}.max_clusters,
                 grid_.cells_per_side() * grid_.cells_per_side(), GridParams{}),
        buffer_(4096) {}

  void step(MonoTimeNs now) {
    grid_.clear();
    std::uint16_t index = 0;
    for (sim::SimLidar* lidar : {&front_, &rear_}) {
      const auto r = lidar->acquire(now, buffer_);
      grid_.insert(index++, std::span<const ObstaclePoint>(buffer_).first(r.point_count));
    }
    const Pose2D pose = world_.robot_pose(1e-9 * static_cast<double>(now));
    const Pose2D motion = have_pose_ ? relative_motion(last_pose_, pose) : Pose2D{};
    last_pose_ = pose;
    have_pose_ = true;
    clustering_.run(grid_);
    tracker_.update(clustering_, now, motion, &grid_);
  }

  const sim::SimWorld& world() const { return world_; }
  const Tracker& tracker() const { return tracker_; }

 private:
  sim::SimWorld world_;
  sim::SimLidar front_;
  sim::SimLidar rear_;
  FusionGrid grid_;
  Clustering clustering_;
  Tracker tracker_;
  std::vector<ObstaclePoint> buffer_;
  Pose2D last_pose_;
  bool have_pose_{false};
};

struct IdStats {
  int cycles{0};        ///< cycles the person was in the scene
  int tracked{0};       ///< ... with a non-tentative track within 0.5 m
  int switches{0};      ///< times that track's id changed
  int distinct{0};      ///< distinct ids it had
  double error_m{0.0};  ///< mean distance of that track to the truth [m]
};

/// Follows person `person` of the scenario for `cycles` cycles after a 20-cycle start.
IdStats follow_person(const char* scenario, const TrackerParams& params, std::uint32_t person,
                      int cycles) {
  SimulatedTracking sim(scenario, params);
  IdStats s;
  std::uint64_t last_id = 0;
  std::vector<std::uint64_t> ids;
  for (int k = 1; k <= cycles; ++k) {
    const MonoTimeNs now = k * kCycleNs;
    sim.step(now);
    if (k < 20) continue;
    const double t = 1e-9 * static_cast<double>(now);
    const Pose2D T_world_base = sim.world().robot_pose(t);
    const Pose2D T_base_world = inverse(T_world_base);
    for (const sim::TruthObject& o : sim.world().truth_at(t)) {
      if (o.id != person) continue;
      ++s.cycles;
      const double c = std::cos(T_base_world.yaw_rad);
      const double sn = std::sin(T_base_world.yaw_rad);
      const double bx = T_base_world.x_m + c * o.x_m - sn * o.y_m;
      const double by = T_base_world.y_m + sn * o.x_m + c * o.y_m;
      const Track* best = nullptr;
      double best_d = 0.5;
      for (const Track& tr : sim.tracker().tracks()) {
        if (tr.state == TrackState::kTentative) continue;
        const double d = std::hypot(tr.x_m - bx, tr.y_m - by);
        if (d < best_d) {
          best_d = d;
          best = &tr;
        }
      }
      if (best == nullptr) continue;
      ++s.tracked;
      s.error_m += best_d;
      if (last_id != 0 && best->id != last_id) ++s.switches;
      if (std::find(ids.begin(), ids.end(), best->id) == ids.end()) ids.push_back(best->id);
      last_id = best->id;
    }
  }
  s.distinct = static_cast<int>(ids.size());
  if (s.tracked > 0) s.error_m /= s.tracked;
  return s;
}

/// The method without composite and split hypotheses.
TrackerParams baseline_params() {
  TrackerParams p;
  p.hypotheses.composite_enabled = false;
  p.hypotheses.split_enabled = false;
  return p;
}

/// Only the steps of the paper (no fragment, birth-grouping or duplicate step, no dilation).
TrackerParams paper_steps_params() {
  TrackerParams p;
  p.fragment_gap_m = 0.0;
  p.birth_group_radius_m = 0.0;
  p.duplicate_merge_cycles = 0;
  p.hypotheses.composite_dilation_cells = 0;
  return p;
}

void print(const char* what, const IdStats& s) {
  std::printf("%-44s %3d id switches, %2d ids, tracked in %4d of %4d cycles, error %.3f m\n", what,
              s.switches, s.distinct, s.tracked, s.cycles, s.error_m);
}

// The paper's key demonstration: the person walking around the robot (through both lidars'
// fields of view, feet often seen as two clusters) keeps one track id for the whole walk
// (60 s: more than four laps) with the full method. The printed comparison shows what the
// composite/split hypotheses and the fragment steps contribute.
TEST(TrackerOnSimulator, PersonWalkingAroundKeepsOneTrackId) {
  const IdStats full = follow_person("walk_around", TrackerParams{}, 1, 1220);
  print("walk_around person 1, full method:", full);
  const IdStats base = follow_person("walk_around", baseline_params(), 1, 1220);
  print("walk_around person 1, no composite/split:", base);
  print("walk_around person 1, paper steps only:",
        follow_person("walk_around", paper_steps_params(), 1, 1220));
  RecordProperty("id_switches", full.switches);
  EXPECT_LT(full.error_m, 0.08);
  EXPECT_LT(full.error_m, base.error_m + 0.005) << "composites do not make the position worse";
  ASSERT_GT(full.cycles, 1150);
  EXPECT_EQ(full.switches, 0);
  EXPECT_EQ(full.distinct, 1);
  EXPECT_GT(static_cast<double>(full.tracked) / full.cycles, 0.98)
      << full.tracked << " of " << full.cycles;
  // The second person, walking by 4 to 6 m away with sparser points, keeps one id too.
  const IdStats second = follow_person("walk_around", TrackerParams{}, 2, 1220);
  print("walk_around person 2, full method:", second);
  EXPECT_EQ(second.switches, 0);
}

// While the robot drives forward (ego-motion in every cycle), the person crossing its path
// keeps one id as long as it is in the grid.
TEST(TrackerOnSimulator, PersonCrossingTheDrivingRobotsPathKeepsOneTrackId) {
  const IdStats full = follow_person("crossing", TrackerParams{}, 1, 600);
  print("crossing person 1, full method:", full);
  ASSERT_GT(full.tracked, 300);
  EXPECT_EQ(full.switches, 0);
}

// The furniture of the static scene is never classified as moving.
TEST(TrackerOnSimulator, StaticSceneIsNeverMoving) {
  SimulatedTracking sim("static_only", TrackerParams{});
  int confirmed = 0;
  int moving = 0;
  for (int k = 1; k <= 300; ++k) {
    sim.step(k * kCycleNs);
    for (const Track& t : sim.tracker().tracks()) {
      if (t.state != TrackState::kConfirmed) continue;
      ++confirmed;
      if (t.is_moving) ++moving;
    }
  }
  std::printf("static_only: %d moving of %d confirmed track-cycles\n", moving, confirmed);
  ASSERT_GT(confirmed, 1000);
  EXPECT_EQ(moving, 0);
}

// Once warmed up, an update (with its hypotheses, association and alignment hook) allocates
// nothing: the hot-path rule. The robot moves, so ego-motion compensation runs too.
TEST(TrackerOnSimulator, AllocatesNothingPerUpdateAfterWarmUp) {
  struct CountingAligner final : ShapeAligner {
    ShapeAlignmentResult align(const ShapeAlignmentQuery& q) override {
      ++calls;
      return {true, q.centroid, 0.0};
    }
    int calls{0};
  } aligner;
  auto world = sim::SimWorld::from_scenario("walk_around").value();
  sim::SimLidar front(world, {0.4, 0.3, 0.2, kPi / 4}, sim::SimLidarParams{}, 0, 1);
  sim::SimLidar rear(world, {-0.4, -0.3, 0.2, -3 * kPi / 4}, sim::SimLidarParams{}, 0, 2);
  std::vector<ObstaclePoint> pts(2000);
  std::vector<std::vector<ObstaclePoint>> scans;
  for (int k = 0; k < 400; ++k) {
    sim::SimLidar& lidar = k % 2 == 0 ? front : rear;
    const auto r = lidar.acquire((k / 2) * kCycleNs, pts);
    scans.emplace_back(pts.begin(), pts.begin() + r.point_count);
  }
  FusionGrid grid(GridParams{});
  Clustering clustering(ClusteringParams{}, grid.cells_per_side());
  Tracker tracker(TrackerParams{}, ClusteringParams{}.max_clusters,
                  grid.cells_per_side() * grid.cells_per_side(), GridParams{});
  tracker.set_shape_aligner(&aligner);
  auto run_cycle = [&](int k) {
    grid.clear();
    grid.insert(0, scans[static_cast<std::size_t>(2 * k)]);
    grid.insert(1, scans[static_cast<std::size_t>(2 * k + 1)]);
    clustering.run(grid);
    tracker.update(clustering, (k + 1) * kCycleNs, Pose2D{0.01, 0.0, 0.001}, &grid);
  };
  for (int k = 0; k < 50; ++k) run_cycle(k);
  std::size_t allocations = 0;
  {
    test::AllocationCounter counter;
    for (int k = 50; k < 200; ++k) run_cycle(k);
    allocations = counter.allocations();
  }
  EXPECT_EQ(allocations, 0U);
  EXPECT_GT(tracker.tracks().size(), 3U);
  EXPECT_EQ(tracker.counters().overlap_overflow, 0U);
  EXPECT_EQ(tracker.counters().hypothesis_overflow, 0U);
  EXPECT_EQ(tracker.counters().candidate_overflow, 0U);
  EXPECT_GT(aligner.calls, 100);
  EXPECT_GT(tracker.counters().composites + tracker.counters().split_parts, 0U)
      << "the run should exercise the composite or split path";
}

// The counter itself sees allocations (so the test above can fail).
TEST(TrackerOnSimulator, AllocationCounterCountsAllocations) {
  test::AllocationCounter counter;
  auto* v = new std::vector<int>(100);
  delete v;
  EXPECT_GE(counter.allocations(), 2U);
}

// The scene flags on every simulated scenario: each confirmed or coasting track is matched to
// the object whose shape is nearest (within 0.3 m, world frame); a walker or vehicle
// (TruthObject::dynamic) should be dynamic_candidate, furniture and walls should not once they
// have been in view longer than background_min_age_s. Printed per scenario and in total (the
// figures of the issue 13 note); the assertions hold the totals to what the rule promises.
double distance_to_shape(const sim::Shape& s, double x, double y) {
  const double dx = x - s.cx_m;
  const double dy = y - s.cy_m;
  if (s.kind == sim::Shape::Kind::kCircle) return std::max(std::hypot(dx, dy) - s.radius_m, 0.0);
  const double c = std::cos(s.yaw_rad);
  const double sn = std::sin(s.yaw_rad);
  const double lx = std::abs(c * dx + sn * dy) - s.half_x_m;
  const double ly = std::abs(-sn * dx + c * dy) - s.half_y_m;
  return std::hypot(std::max(lx, 0.0), std::max(ly, 0.0));
}

TEST(TrackerOnSimulator, SceneFlagsOnEveryScenario) {
  const double warm_up_s = TrackerParams{}.scene.background_min_age_s + 1.0;
  struct Tally {
    long dynamic_cycles{0}, dynamic_flagged{0};  // track-cycles on walkers/vehicles
    long static_cycles{0}, static_flagged{0};    // on furniture/walls, after warm-up
    long static_background{0};                   // ... of those, static_background
    int walkers{0}, walkers_flagged{0};          // objects: >= 90 % of cycles flagged
    int statics{0}, statics_quiet{0};            // objects: <= 10 % of cycles flagged
  };
  Tally total;
  std::vector<sim::Shape> shapes;
  for (const std::string_view name : sim::SimWorld::scenario_names()) {
    if (name == "hundreds") continue;  // a load test: objects packed closer than the match gate
    SimulatedTracking sim(std::string(name).c_str(), TrackerParams{});
    Tally tally;
    std::map<std::uint32_t, std::pair<long, long>> per_object;  // (cycles, flagged)
    std::map<std::uint32_t, bool> dynamic_object;
    const int cycles = 600;  // 30 s
    for (int k = 1; k <= cycles; ++k) {
      const MonoTimeNs now = k * kCycleNs;
      sim.step(now);
      const double t = 1e-9 * static_cast<double>(now);
      const Pose2D T_world_base = sim.world().robot_pose(t);
      sim.world().shapes_at(t, shapes);
      for (const sim::TruthObject& o : sim.world().truth_at(t)) dynamic_object[o.id] = o.dynamic;
      const double c = std::cos(T_world_base.yaw_rad);
      const double sn = std::sin(T_world_base.yaw_rad);
      for (const Track& tr : sim.tracker().tracks()) {
        if (tr.state == TrackState::kTentative) continue;
        const double wx = T_world_base.x_m + c * tr.x_m - sn * tr.y_m;
        const double wy = T_world_base.y_m + sn * tr.x_m + c * tr.y_m;
        double best = 0.3;
        std::uint32_t object = 0;
        for (const sim::Shape& s : shapes) {
          const double d = distance_to_shape(s, wx, wy);
          if (d < best) {
            best = d;
            object = s.object_id;
          }
        }
        if (object == 0 || dynamic_object.count(object) == 0) continue;
        const bool dynamic = dynamic_object[object];
        if (dynamic) {
          ++tally.dynamic_cycles;
          tally.dynamic_flagged += tr.dynamic_candidate ? 1 : 0;
        } else {
          if (t < warm_up_s) continue;
          ++tally.static_cycles;
          tally.static_flagged += tr.dynamic_candidate ? 1 : 0;
          tally.static_background += tr.static_background ? 1 : 0;
        }
        auto& po = per_object[object];
        ++po.first;
        po.second += tr.dynamic_candidate ? 1 : 0;
      }
    }
    for (const auto& [object, po] : per_object) {
      if (dynamic_object[object]) {
        ++tally.walkers;
        tally.walkers_flagged += po.second >= 0.9 * static_cast<double>(po.first) ? 1 : 0;
      } else {
        ++tally.statics;
        tally.statics_quiet += po.second <= 0.1 * static_cast<double>(po.first) ? 1 : 0;
      }
    }
    std::printf(
        "%-14s dynamic objects %2d/%2d flagged (track-cycles %5.1f %%), static objects %2d/%2d "
        "not flagged (track-cycles flagged %5.1f %%, background %5.1f %%)\n",
        std::string(name).c_str(), tally.walkers_flagged, tally.walkers,
        tally.dynamic_cycles ? 100.0 * tally.dynamic_flagged / tally.dynamic_cycles : 0.0,
        tally.statics_quiet, tally.statics,
        tally.static_cycles ? 100.0 * tally.static_flagged / tally.static_cycles : 0.0,
        tally.static_cycles ? 100.0 * tally.static_background / tally.static_cycles : 0.0);
    total.dynamic_cycles += tally.dynamic_cycles;
    total.dynamic_flagged += tally.dynamic_flagged;
    total.static_cycles += tally.static_cycles;
    total.static_flagged += tally.static_flagged;
    total.static_background += tally.static_background;
    total.walkers += tally.walkers;
    total.walkers_flagged += tally.walkers_flagged;
    total.statics += tally.statics;
    total.statics_quiet += tally.statics_quiet;
  }
  const double dyn_share = static_cast<double>(total.dynamic_flagged) / total.dynamic_cycles;
  const double static_share = static_cast<double>(total.static_flagged) / total.static_cycles;
  std::printf(
      "all: dynamic objects %d/%d flagged (track-cycles %.1f %%), static objects %d/%d not "
      "flagged (track-cycles flagged %.1f %%, background %.1f %%)\n",
      total.walkers_flagged, total.walkers, 100.0 * dyn_share, total.statics_quiet, total.statics,
      100.0 * static_share, 100.0 * total.static_background / total.static_cycles);
  RecordProperty("dynamic_flagged_percent", static_cast<int>(100.0 * dyn_share));
  RecordProperty("static_flagged_percent", static_cast<int>(100.0 * static_share));
  ASSERT_GT(total.dynamic_cycles, 1000);
  ASSERT_GT(total.static_cycles, 1000);
  EXPECT_GT(dyn_share, 0.9);
  EXPECT_LT(static_share, 0.1);
}

}  // namespace
}  // namespace safetrack
