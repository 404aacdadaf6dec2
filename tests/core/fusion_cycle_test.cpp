// The fusion cycle on the simulated robot: the same cycle the daemon runs, fed by two simulated
// corner lidars, checked against the simulator's ground truth.
#include "safetrack/core/fusion_cycle.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "alloc_counter.hpp"
#include "safetrack/core/pose2d.hpp"
#include "safetrack/drivers/sim/sim_lidar.hpp"

namespace safetrack {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr MonoTimeNs kCycleNs = 50'000'000;

class SimulatedRobot {
 public:
  explicit SimulatedRobot(const char* scenario)
      : world_(sim::SimWorld::from_scenario(scenario).value()),
        front_(world_, {0.4, 0.3, 0.2, kPi / 4}, sim::SimLidarParams{}, 0, 1),
        rear_(world_, {-0.4, -0.3, 0.2, -3 * kPi / 4}, sim::SimLidarParams{}, 0, 2),
        cycle_(FusionParams{}, std::vector<std::size_t>{4096, 4096}),
        buffer_(4096) {}

  void step(MonoTimeNs now) {
    cycle_.begin();
    std::uint16_t index = 0;
    for (sim::SimLidar* lidar : {&front_, &rear_}) {
      const auto r = lidar->acquire(now, buffer_);
      BatchHeader h;
      h.sensor_index = index++;
      h.stamp_ns = r.stamp_ns;
      h.point_count = r.point_count;
      cycle_.add_batch(h, std::span<const ObstaclePoint>(buffer_).first(r.point_count));
    }
    const Pose2D pose = world_.robot_pose(1e-9 * static_cast<double>(now));
    const Pose2D motion = have_pose_ ? relative_motion(last_pose_, pose) : Pose2D{};
    last_pose_ = pose;
    have_pose_ = true;
    cycle_.finish(now, motion);
  }

  const sim::SimWorld& world() const { return world_; }
  const FusionCycle& cycle() const { return cycle_; }

 private:
  sim::SimWorld world_;
  sim::SimLidar front_;
  sim::SimLidar rear_;
  FusionCycle cycle_;
  std::vector<ObstaclePoint> buffer_;
  Pose2D last_pose_;
  bool have_pose_{false};
};

// Once warmed up, a fusion cycle allocates nothing (the hot-path rule).
TEST(FusionCycle, AllocatesNothingPerCycleAfterWarmUp) {
  SimulatedRobot robot("walk_around");
  MonoTimeNs now = kCycleNs;
  for (int k = 0; k < 40; ++k, now += kCycleNs) robot.step(now);
  // Count only the fusion cycle: the simulated sensors are not on the hot path.
  FusionCycle cycle(FusionParams{}, std::vector<std::size_t>{2000});
  std::vector<ObstaclePoint> pts(2000);
  auto world = sim::SimWorld::from_scenario("walk_around").value();
  sim::SimLidar lidar(world, {0.4, 0.3, 0.2, kPi / 4}, sim::SimLidarParams{}, 0, 1);
  std::vector<std::vector<ObstaclePoint>> scans;
  for (int k = 0; k < 200; ++k) {
    const auto r = lidar.acquire(k * kCycleNs, pts);
    scans.emplace_back(pts.begin(), pts.begin() + r.point_count);
  }
  auto run_cycle = [&](int k) {
    BatchHeader h;
    h.stamp_ns = (k + 1) * kCycleNs;
    cycle.begin();
    cycle.add_batch(h, scans[static_cast<std::size_t>(k)]);
    cycle.finish(h.stamp_ns, Pose2D{0.01, 0.0, 0.001});  // moving: the transform path runs too
  };
  for (int k = 0; k < 50; ++k) run_cycle(k);
  std::size_t allocations = 0;
  {
    test::AllocationCounter counter;
    for (int k = 50; k < 200; ++k) run_cycle(k);
    allocations = counter.allocations();
  }
  EXPECT_EQ(allocations, 0U);
  EXPECT_GT(cycle.stats().tracks, 0U);
}

// The counter itself sees allocations (so the test above can fail).
TEST(FusionCycle, AllocationCounterCountsAllocations) {
  test::AllocationCounter counter;
  auto* v = new std::vector<int>(100);
  delete v;
  EXPECT_GE(counter.allocations(), 2U);
}

// A sensor slower than the fusion loop: a cycle without a new batch (the fallback deadline) runs
// no tracker update; its occupied cells are the last update's, moved with the robot to the
// cycle's stamp, until they are max_batch_age_s old.
TEST(FusionCycle, FallbackCycleMovesTheOccupancyButRunsNoUpdate) {
  FusionParams params;
  params.max_batch_age_s = 0.2;
  FusionCycle cycle(params, std::vector<std::size_t>{16});
  const std::vector<ObstaclePoint> pts{{1.05F, 0.05F, 0.3F}};
  BatchHeader h;
  h.stamp_ns = kCycleNs;
  cycle.begin();
  cycle.add_batch(h, pts);
  cycle.finish(kCycleNs, Pose2D{});
  EXPECT_EQ(cycle.fused_sensor_mask(), 1U);
  EXPECT_EQ(cycle.stats().updates, 1U);
  // Next cycle, no new batch, robot moved 0.5 m forward: no update; the cell is 0.5 m closer.
  cycle.begin();
  cycle.finish(2 * kCycleNs, Pose2D{0.5, 0.0, 0.0});
  EXPECT_EQ(cycle.stats().updates, 0U);
  EXPECT_EQ(cycle.fused_sensor_mask(), 0U);
  EXPECT_EQ(cycle.update_stamp_ns(), kCycleNs);
  EXPECT_EQ(cycle.output_stamp_ns(), 2 * kCycleNs);
  ASSERT_EQ(cycle.occupied_discs().centres.size(), 1U);
  EXPECT_NEAR(cycle.occupied_discs().centres[0].x(), 0.55, 1e-6);
  // Too old: no longer occupied.
  cycle.begin();
  cycle.finish(6 * kCycleNs, Pose2D{});
  EXPECT_TRUE(cycle.occupied_discs().centres.empty());
  EXPECT_EQ(cycle.stats().total_updates, 1U);
}

// Step 2 of the method: a sensor's last aggregate_scans batches are fused together, each moved
// into the current frame by the odometry since it was taken, so a foot seen in one scan and not
// the next stays in the grid. With aggregate_scans = 1 only the newest batch counts.
TEST(FusionCycle, AggregatesTheLastScansOfASensorCorrectedByOdometry) {
  for (const int k : {1, 2}) {
    FusionParams params;
    params.aggregate_scans = k;
    params.max_batch_age_s = 1.0;
    FusionCycle cycle(params, std::vector<std::size_t>{16});
    BatchHeader h;
    // Scan 1: a foot 2 m ahead. The robot then drives 0.3 m forward.
    h.stamp_ns = kCycleNs;
    cycle.begin();
    cycle.add_batch(h, std::vector<ObstaclePoint>{{2.05F, 0.05F, 0.1F}});
    cycle.finish(h.stamp_ns, Pose2D{});
    // Scan 2: the foot is not seen, another object is 1 m to the left.
    h.stamp_ns = 2 * kCycleNs;
    cycle.begin();
    cycle.add_batch(h, std::vector<ObstaclePoint>{{0.05F, 1.05F, 0.1F}});
    cycle.finish(h.stamp_ns, Pose2D{0.3, 0.0, 0.0});
    const auto clusters = cycle.clustering().clusters();
    if (k == 1) {
      ASSERT_EQ(clusters.size(), 1U) << "only the newest scan";
      EXPECT_NEAR(clusters[0].centroid_y_m, 1.05, 1e-6);
    } else {
      ASSERT_EQ(clusters.size(), 2U) << "both scans";
      // The foot of scan 1, moved into the current frame: 0.3 m closer.
      const bool first_is_foot = clusters[0].centroid_x_m > 1.0;
      const auto& foot = clusters[first_is_foot ? 0 : 1];
      EXPECT_NEAR(foot.centroid_x_m, 1.75, 1e-6);
      EXPECT_NEAR(foot.centroid_y_m, 0.05, 1e-6);
    }
  }
}

// A batch of a sensor that is not configured is counted, not fused; points beyond the sensor's
// capacity are counted as truncated.
TEST(FusionCycle, CountsUnknownSensorsAndTruncatedPoints) {
  FusionCycle cycle(FusionParams{}, std::vector<std::size_t>{2});
  const std::vector<ObstaclePoint> pts{{1.0F, 0.0F, 0.3F}, {1.0F, 0.1F, 0.3F}, {1.0F, 0.2F, 0.3F}};
  BatchHeader h;
  h.stamp_ns = kCycleNs;
  cycle.begin();
  cycle.add_batch(h, pts);
  h.sensor_index = 5;
  cycle.add_batch(h, pts);
  cycle.finish(kCycleNs, Pose2D{});
  EXPECT_EQ(cycle.stats().truncated_points, 1U);
  EXPECT_EQ(cycle.stats().unknown_sensor, 1U);
  EXPECT_EQ(cycle.stats().points, 2U);
}

// The person walking around the robot is tracked in most cycles within 0.4 m of the truth.
TEST(FusionCycle, TracksThePersonWalkingAroundTheRobot) {
  SimulatedRobot robot("walk_around");
  int cycles = 0;
  int tracked = 0;
  for (MonoTimeNs now = kCycleNs; now < 400 * kCycleNs; now += kCycleNs) {
    robot.step(now);
    if (now < 20 * kCycleNs) continue;  // let tracks confirm
    const double t = 1e-9 * static_cast<double>(now);
    for (const sim::TruthObject& o : robot.world().truth_at(t)) {
      if (o.id != 1) continue;
      ++cycles;
      // Robot is stationary at the origin in walk_around: world frame = base frame.
      for (const Track& tr : robot.cycle().tracks()) {
        if (tr.state != TrackState::kTentative &&
            std::hypot(tr.x_m - o.x_m, tr.y_m - o.y_m) < 0.4) {
          ++tracked;
          break;
        }
      }
    }
  }
  ASSERT_GT(cycles, 300);
  EXPECT_GT(static_cast<double>(tracked) / cycles, 0.9) << tracked << " of " << cycles;
}

// The furniture is tracked and almost never classified as moving. This first tracker takes the
// centroid as the position, so a partly occluded wall whose visible end flickers with range noise
// can show apparent motion for a cycle or two; shape alignment (the tracking issue) removes that.
// The bound here is what the baseline must keep.
TEST(FusionCycle, StaticSceneIsAlmostNeverMoving) {
  SimulatedRobot robot("static_only");
  int confirmed_cycles = 0;
  int moving_cycles = 0;
  for (MonoTimeNs now = kCycleNs; now < 200 * kCycleNs; now += kCycleNs) {
    robot.step(now);
    for (const Track& tr : robot.cycle().tracks()) {
      if (tr.state != TrackState::kConfirmed) continue;
      ++confirmed_cycles;
      if (tr.is_moving) ++moving_cycles;
    }
  }
  EXPECT_GE(robot.cycle().tracks().size(), 4U);
  ASSERT_GT(confirmed_cycles, 500);
  EXPECT_LT(static_cast<double>(moving_cycles) / confirmed_cycles, 0.01)
      << moving_cycles << " of " << confirmed_cycles;
}

// --- Measurement time (issue 13): a target walking at a known speed along y at x = 3 m. ---

constexpr double kTargetX = 3.0;
constexpr double kTargetY0 = -2.0;    // at t = 0
constexpr double kTargetSpeed = 1.2;  // [m/s]

double target_y(MonoTimeNs t) {
  return kTargetY0 + kTargetSpeed * 1e-9 * static_cast<double>(t);
}

// The target as a sensor sees it at `t`: a filled disc of 0.25 m radius, points 2 cm apart.
std::vector<ObstaclePoint> target_points(MonoTimeNs t) {
  std::vector<ObstaclePoint> pts;
  const double cy = target_y(t);
  for (double dx = -0.25; dx <= 0.25; dx += 0.02) {
    for (double dy = -0.25; dy <= 0.25; dy += 0.02) {
      if (dx * dx + dy * dy > 0.0625) continue;
      pts.push_back({static_cast<float>(kTargetX + dx), static_cast<float>(cy + dy), 0.5F});
    }
  }
  return pts;
}

/// The track nearest the target's truth at `t`; nullptr if none.
const Track* nearest_track(std::span<const Track> tracks, MonoTimeNs t) {
  const Track* best = nullptr;
  double best_d = 1e9;
  for (const Track& tr : tracks) {
    const double d = std::hypot(tr.x_m - kTargetX, tr.y_m - target_y(t));
    if (d < best_d) {
      best_d = d;
      best = &tr;
    }
  }
  return best;
}

double position_error(const Track& tr, MonoTimeNs t) {
  return std::hypot(tr.x_m - kTargetX, tr.y_m - target_y(t));
}

// Every batch is taken 100 ms before the cycle that fuses it (a real lidar's scan period plus
// transport). The track at the cycle's stamp must be where the target is at that stamp, not where
// it was when the scan was taken (1.2 m/s x 0.1 s = 12 cm behind).
TEST(FusionCycleMeasurementTime, TrackAtTheOutputStampMatchesTheTruthAtThatStamp) {
  FusionParams params;
  params.aggregate_scans = 1;  // one scan per update: the lag of the stamp alone
  FusionCycle cycle(params, std::vector<std::size_t>{1024});
  constexpr MonoTimeNs kLagNs = 100'000'000;
  double worst = 0.0;
  int checked = 0;
  for (MonoTimeNs now = 2 * kCycleNs; now <= 60 * kCycleNs; now += kCycleNs) {
    BatchHeader h;
    h.stamp_ns = now - kLagNs;
    const std::vector<ObstaclePoint> pts = target_points(h.stamp_ns);
    cycle.begin();
    cycle.add_batch(h, pts);
    cycle.finish(now, Pose2D{});
    if (now < 30 * kCycleNs) continue;  // the velocity converges
    const Track* tr = nearest_track(cycle.tracks(), now);
    ASSERT_NE(tr, nullptr);
    worst = std::max(worst, position_error(*tr, now));
    ++checked;
  }
  EXPECT_EQ(checked, 31);
  EXPECT_LT(worst, 0.04) << "the track at the cycle's stamp is off the truth at that stamp";
}

// Two sensors whose batches arrive in one cycle in the opposite order of their stamps: each is
// an update of its own, in stamp order (none is skipped as not advancing), the track's last
// measurement is the newest batch's stamp, and the output at the cycle's stamp is on the truth.
TEST(FusionCycleMeasurementTime, TwoSensorsWithInterleavedStampsUpdateInTimeOrder) {
  FusionCycle cycle(FusionParams{}, std::vector<std::size_t>{1024, 1024});
  double worst = 0.0;
  for (MonoTimeNs now = 2 * kCycleNs; now <= 60 * kCycleNs; now += kCycleNs) {
    BatchHeader late_sensor;  // sensor 0: taken 45 ms before the cycle, added second
    late_sensor.sensor_index = 0;
    late_sensor.stamp_ns = now - 45'000'000;
    BatchHeader early_sensor;  // sensor 1: taken 20 ms before the cycle, added first
    early_sensor.sensor_index = 1;
    early_sensor.stamp_ns = now - 20'000'000;
    cycle.begin();
    cycle.add_batch(early_sensor, target_points(early_sensor.stamp_ns));
    cycle.add_batch(late_sensor, target_points(late_sensor.stamp_ns));
    cycle.finish(now, Pose2D{});
    // (The first update of all takes both at once: start-up.)
    EXPECT_EQ(cycle.stats().updates, now == 2 * kCycleNs ? 1U : 2U);
    EXPECT_EQ(cycle.update_stamp_ns(), early_sensor.stamp_ns);
    if (now < 30 * kCycleNs) continue;
    const Track* tr = nearest_track(cycle.tracks(), now);
    ASSERT_NE(tr, nullptr);
    EXPECT_EQ(tr->last_seen_ns, early_sensor.stamp_ns) << "measured at the newest batch's stamp";
    worst = std::max(worst, position_error(*tr, now));
  }
  EXPECT_EQ(cycle.tracker().counters().skipped_stamps, 0U) << "an update out of time order";
  EXPECT_EQ(cycle.stats().late_batches, 0U);
  EXPECT_LT(worst, 0.06);
}

// A batch older than the tracker's last update (it arrived after a newer batch of another sensor
// was used) cannot update the past: it runs no update, is counted, and is fused into the next
// update's grid as held data, placed by odometry at its own stamp.
TEST(FusionCycleMeasurementTime, LateBatchIsHeldDataForTheNextUpdate) {
  FusionCycle cycle(FusionParams{}, std::vector<std::size_t>{16, 16});
  PoseHistory odometry(64);
  // The robot drives forward at 1 m/s along x.
  for (MonoTimeNs t = 0; t <= 400'000'000; t += 10'000'000) {
    ASSERT_TRUE(odometry.push(t, {1e-9 * static_cast<double>(t), 0.0, 0.0}));
  }
  BatchHeader a;
  a.sensor_index = 0;
  BatchHeader b;
  b.sensor_index = 1;
  const std::vector<ObstaclePoint> wall{{-2.05F, 3.05F, 0.3F}};
  const std::vector<ObstaclePoint> post{{2.05F, -1.05F, 0.3F}};
  // Both sensors once: the first update.
  a.stamp_ns = 90'000'000;
  b.stamp_ns = 95'000'000;
  cycle.begin();
  cycle.add_batch(a, wall);
  cycle.add_batch(b, post);
  cycle.finish(100'000'000, odometry);
  ASSERT_EQ(cycle.update_stamp_ns(), 95'000'000);
  // Sensor 0 at 200 ms, updating.
  a.stamp_ns = 200'000'000;
  cycle.begin();
  cycle.add_batch(a, wall);
  cycle.finish(205'000'000, odometry);
  EXPECT_EQ(cycle.stats().updates, 1U);
  // Sensor 1's next batch, taken at 180 ms, arrives now: late.
  b.stamp_ns = 180'000'000;
  const std::vector<ObstaclePoint> moved_post{{3.05F, -1.05F, 0.3F}};
  cycle.begin();
  cycle.add_batch(b, moved_post);
  cycle.finish(210'000'000, odometry);
  EXPECT_EQ(cycle.stats().updates, 0U) << "a late batch runs no update";
  EXPECT_EQ(cycle.stats().late_batches, 1U);
  EXPECT_EQ(cycle.update_stamp_ns(), 200'000'000);
  // The next update (sensor 0 at 250 ms) fuses it, moved by the robot's 0.07 m since 180 ms.
  a.stamp_ns = 250'000'000;
  cycle.begin();
  cycle.add_batch(a, wall);
  cycle.finish(255'000'000, odometry);
  EXPECT_EQ(cycle.fused_sensor_mask(), 3U);
  bool found = false;
  for (const Cluster& c : cycle.clustering().clusters()) {
    if (c.centroid_y_m < 0.0 && std::abs(c.centroid_x_m - (3.05 - 0.07)) < 0.051) found = true;
  }
  EXPECT_TRUE(found) << "the late batch, placed at its own stamp, in the next update's grid";
}

// Fallback cycles do not re-use a held batch as current: one scan of an object and two cycles
// without a new batch leave its track measured once (tentative), not three times (confirmed).
TEST(FusionCycleMeasurementTime, FallbackCyclesDoNotReuseABatchAsCurrent) {
  FusionCycle cycle(FusionParams{}, std::vector<std::size_t>{1024});
  BatchHeader h;
  h.stamp_ns = kCycleNs;
  cycle.begin();
  cycle.add_batch(h, target_points(h.stamp_ns));
  cycle.finish(kCycleNs + 5'000'000, Pose2D{});
  ASSERT_EQ(cycle.tracks().size(), 1U);
  for (int k = 2; k <= 3; ++k) {
    cycle.begin();
    cycle.finish(k * kCycleNs, Pose2D{});
  }
  ASSERT_EQ(cycle.tracks().size(), 1U);
  EXPECT_EQ(cycle.tracks()[0].hits, 1U);
  EXPECT_EQ(cycle.tracks()[0].state, TrackState::kTentative);
}

// The odometry motion given to the tracker is the motion between the two batches' stamps, not
// between two cycle stamps: a static post seen from a robot driving at 1 m/s, scans 30-70 ms
// before their cycles (irregularly), stays still and where it is.
TEST(FusionCycleMeasurementTime, EgoMotionIsTakenBetweenAcquisitionStamps) {
  FusionParams params;
  params.aggregate_scans = 1;
  FusionCycle cycle(params, std::vector<std::size_t>{1024});
  PoseHistory odometry(64);
  const auto robot_x = [](MonoTimeNs t) { return 1e-9 * static_cast<double>(t); };
  double worst = 0.0;
  for (MonoTimeNs now = 2 * kCycleNs; now <= 40 * kCycleNs; now += kCycleNs) {
    ASSERT_TRUE(odometry.push(now, {robot_x(now), 0.0, 0.0}));
    BatchHeader h;
    h.stamp_ns = now - ((now / kCycleNs) % 2 == 0 ? 30'000'000 : 70'000'000);
    // The post at x = 6 m in the odometry frame, in the base frame at the scan's stamp.
    std::vector<ObstaclePoint> pts;
    for (double dx = -0.1; dx <= 0.1; dx += 0.02) {
      for (double dy = -0.1; dy <= 0.1; dy += 0.02) {
        pts.push_back({static_cast<float>(6.0 - robot_x(h.stamp_ns) + dx),
                       static_cast<float>(1.0 + dy), 0.5F});
      }
    }
    cycle.begin();
    cycle.add_batch(h, pts);
    cycle.finish(now, odometry);
    if (now < 10 * kCycleNs) continue;
    ASSERT_EQ(cycle.tracks().size(), 1U);
    const Track& tr = cycle.tracks()[0];
    // At the output stamp the post is at 6 - robot_x(now) in the base frame.
    // Along the robot's motion (across it, the cells quantise the post's 0.2 m to 0.05 m off).
    worst = std::max(worst, std::abs(tr.x_m - (6.0 - robot_x(now))));
    EXPECT_NEAR(tr.y_m, 1.0, 0.06);
    EXPECT_FALSE(tr.is_moving);
  }
  EXPECT_LT(worst, 0.03);
}

// Start-up: the first update waits for every sensor's first batch (tracks born from the whole
// picture), at most until the oldest is half max_batch_age_s old.
TEST(FusionCycleMeasurementTime, FirstUpdateWaitsForEverySensor) {
  FusionCycle cycle(FusionParams{}, std::vector<std::size_t>{16, 16});
  const std::vector<ObstaclePoint> pts{{1.05F, 0.05F, 0.3F}};
  BatchHeader h;
  h.stamp_ns = kCycleNs;
  cycle.begin();
  cycle.add_batch(h, pts);
  cycle.finish(kCycleNs + 1, Pose2D{});
  EXPECT_EQ(cycle.stats().total_updates, 0U);
  h.sensor_index = 1;
  h.stamp_ns = kCycleNs + 10'000'000;
  cycle.begin();
  cycle.add_batch(h, pts);
  cycle.finish(h.stamp_ns + 1, Pose2D{});
  EXPECT_EQ(cycle.stats().updates, 1U);
  EXPECT_EQ(cycle.fused_sensor_mask(), 3U);
  EXPECT_EQ(cycle.update_stamp_ns(), h.stamp_ns);
  // A sensor that never delivers holds the first update back for max_batch_age_s / 2 only.
  FusionCycle lonely(FusionParams{}, std::vector<std::size_t>{16, 16});
  h.sensor_index = 0;
  h.stamp_ns = kCycleNs;
  lonely.begin();
  lonely.add_batch(h, pts);
  lonely.finish(kCycleNs + 1, Pose2D{});
  EXPECT_EQ(lonely.stats().total_updates, 0U);
  lonely.begin();
  lonely.finish(kCycleNs + 130'000'000, Pose2D{});
  EXPECT_EQ(lonely.stats().total_updates, 1U);
}

}  // namespace
}  // namespace safetrack
