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

// A sensor slower than the fusion loop still contributes every cycle: its latest batch is held
// (and moved with the robot) until it is max_batch_age_s old.
TEST(FusionCycle, HoldsTheLatestBatchOfASlowSensor) {
  FusionParams params;
  params.max_batch_age_s = 0.2;
  FusionCycle cycle(params, std::vector<std::size_t>{16, 16});
  const std::vector<ObstaclePoint> pts{{1.05F, 0.05F, 0.3F}};
  BatchHeader h;
  h.sensor_index = 1;
  h.stamp_ns = kCycleNs;
  cycle.begin();
  cycle.add_batch(h, pts);
  cycle.finish(kCycleNs, Pose2D{});
  EXPECT_EQ(cycle.fused_sensor_mask(), 2U);
  // Next cycle, no new batch, robot moved 0.5 m forward: the held point is now 0.5 m closer.
  cycle.begin();
  cycle.finish(2 * kCycleNs, Pose2D{0.5, 0.0, 0.0});
  EXPECT_EQ(cycle.fused_sensor_mask(), 2U);
  ASSERT_EQ(cycle.clustering().clusters().size(), 1U);
  EXPECT_NEAR(cycle.clustering().clusters()[0].centroid_x_m, 0.55, 1e-6);
  // Too old: no longer fused.
  cycle.begin();
  cycle.finish(6 * kCycleNs, Pose2D{});
  EXPECT_EQ(cycle.fused_sensor_mask(), 0U);
  EXPECT_TRUE(cycle.clustering().clusters().empty());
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

}  // namespace
}  // namespace safetrack
