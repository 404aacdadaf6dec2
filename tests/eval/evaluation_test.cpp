// The evaluation around the metrics (tools/eval): reading safetrack-echo recordings, the ground
// truth in the robot frame, the simulated run, and the in-process runner on the simulated
// scenarios.
#include "safetrack/eval/evaluation.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <sstream>
#include <string>
#include <vector>

#include "safetrack/core/pose2d.hpp"

namespace safetrack::eval {
namespace {

// The daemon's health assumption gives the scenario and its time zero.
TEST(TrackLog, ParsesTheSimulatedRobotAssumption) {
  const auto info = parse_sim_assumption(
      "simulated robot: scenario crowd, scenario time 0 at monotonic 12345 ns");
  ASSERT_TRUE(info.has_value());
  EXPECT_EQ(info->scenario, "crowd");
  EXPECT_EQ(info->epoch_ns, 12345);
  EXPECT_FALSE(parse_sim_assumption("robot footprint from config").has_value());
  EXPECT_FALSE(parse_sim_assumption("simulated robot: scenario x, no time").has_value());
}

// JSON lines as safetrack-echo prints them: tracks frames, the health line's epoch, other topics
// and garbage skipped.
TEST(TrackLog, ReadsEchoJsonLines) {
  std::istringstream in(
      R"({"topic":"safetrack/health","robot_id":"sim_demo","stamp_ns":5,"state":"ok","assumptions":["a","simulated robot: scenario walk_around, scenario time 0 at monotonic 1000 ns"],"messages":[]})"
      "\n"
      R"({"topic":"safetrack/tracks","robot_id":"sim_demo","stamp_ns":2000,"cycle":1,"cell_size_m":0.1,"grid_origin_x_m":-8,"grid_origin_y_m":-8,"tracks":[{"id":4,"x_m":1.5,"y_m":-0.5,"vx_mps":0.0,"vy_mps":0.0,"covariance":[],"is_moving":true,"height_min_m":0.2,"height_max_m":0.2,"sensor_mask":1,"age_s":0.1,"state":"tentative","footprint":[[1,2]]}]})"
      "\n"
      "not json\n"
      R"({"topic":"safetrack/safety_command","stamp_ns":3})"
      "\n"
      R"({"topic":"safetrack/tracks","stamp_ns":3000,"tracks":[]})"
      "\n");
  auto log = read_track_log(in);
  ASSERT_TRUE(log.has_value()) << log.error();
  ASSERT_TRUE(log->sim.has_value());
  EXPECT_EQ(log->sim->scenario, "walk_around");
  EXPECT_EQ(log->sim->epoch_ns, 1000);
  ASSERT_EQ(log->frames.size(), 2U);
  EXPECT_EQ(log->frames[0].stamp_ns, 2000);
  ASSERT_EQ(log->frames[0].tracks.size(), 1U);
  EXPECT_EQ(log->frames[0].tracks[0].id, 4U);
  EXPECT_EQ(log->frames[0].tracks[0].state, TrackState::kTentative);
  EXPECT_TRUE(log->frames[0].tracks[0].is_moving);
  EXPECT_EQ(log->skipped_lines, 2U);
}

// A tracks line without its fields is an error naming the line.
TEST(TrackLog, MissingFieldsAreAnError) {
  std::istringstream in(R"({"topic":"safetrack/tracks","stamp_ns":1,"tracks":[{"id":1}]})");
  auto log = read_track_log(in);
  ASSERT_FALSE(log.has_value());
  EXPECT_NE(log.error().find("line 1"), std::string::npos);
}

// Ground truth is in the robot frame of the time: in crossing the robot drives +x at 0.5 m/s from
// (-3, 0), so the table at world (2.6, -2.4) is at base (5.6 - 0.5 t, -2.4).
TEST(GroundTruthTest, IsInTheRobotFrame) {
  const auto world = sim::SimWorld::from_scenario("crossing").value();
  TruthParams params;
  params.min_visible_hits = 0;
  GroundTruth truth(world, {}, params);
  for (const double t : {0.0, 4.0, 6.0}) {
    bool found = false;
    for (const GtObject& g : truth.at(t)) {
      if (g.id != 100) continue;
      found = true;
      EXPECT_NEAR(g.x_m, 5.6 - 0.5 * t, 1e-9);
      EXPECT_NEAR(g.y_m, -2.4, 1e-9);
      EXPECT_EQ(g.cls, ObjectClass::kStatic);
      EXPECT_EQ(g.footprint.size(), 5U);  // four legs and the top
    }
    EXPECT_TRUE(found) << t;
  }
}

// An object no lidar beam hits is don't-care; with visibility off it is evaluated.
TEST(GroundTruthTest, HiddenObjectsAreDontCare) {
  // A post right behind a wide box, seen from a lidar at the origin looking +x.
  sim::Shape wall;
  wall.kind = sim::Shape::Kind::kBox;
  wall.cx_m = 2.0;
  wall.half_x_m = 0.1;
  wall.half_y_m = 1.5;
  wall.z_max_m = 2.0;
  wall.object_id = 1;
  sim::Shape post;
  post.kind = sim::Shape::Kind::kCircle;
  post.cx_m = 4.0;
  post.radius_m = 0.1;
  post.z_max_m = 2.0;
  post.object_id = 2;
  const sim::SimWorld world(
      sim::RobotMotion{},
      {sim::StaticObject{1, "wall", {wall}}, sim::StaticObject{2, "post", {post}}}, {});
  sim::SimLidarParams p;
  p.fov_rad = 1.0;
  p.beams = 101;
  const std::vector<LidarSpec> lidars{LidarSpec{sim::LidarMount{0, 0, 0.2, 0}, p}};
  GroundTruth seen(world, lidars, TruthParams{});
  const auto& a = seen.at(0.0);
  ASSERT_EQ(a.size(), 2U);
  EXPECT_TRUE(a[0].evaluated);
  EXPECT_FALSE(a[1].evaluated);
  EXPECT_EQ(seen.hidden_object_frames(), 1U);
  TruthParams all;
  all.min_visible_hits = 0;
  GroundTruth everything(world, lidars, all);
  EXPECT_TRUE(everything.at(0.0)[1].evaluated);
}

// A pipeline that tracks nothing and notes what the simulation gives it.
class ProbePipeline final : public TrackingPipeline {
 public:
  struct Batch {
    std::uint16_t sensor;
    std::uint64_t sequence;
    MonoTimeNs stamp_ns;
    std::uint32_t points;
    std::uint64_t cycle;  // finished cycles before this batch
  };
  void begin() override { ++begun; }
  void add_batch(const BatchHeader& h, std::span<const ObstaclePoint> p) override {
    batches.push_back(Batch{h.sensor_index, h.sequence, h.stamp_ns, h.point_count, finished});
    EXPECT_EQ(p.size(), h.point_count);
  }
  void finish(MonoTimeNs stamp_ns, const Pose2D& motion) override {
    ++finished;
    stamps.push_back(stamp_ns);
    motions.push_back(motion);
  }
  std::span<const Track> tracks() const override { return {}; }

  std::uint64_t begun{0};
  std::uint64_t finished{0};
  std::vector<Batch> batches;
  std::vector<MonoTimeNs> stamps;
  std::vector<Pose2D> motions;
};

// The simulated run: one callback per fusion cycle after the pipeline finished it, at k / rate;
// each lidar's scans at its own rate and phase, in sequence, each into the first cycle at or
// after its time; without odometry noise the odometry is the true pose and the motion between
// cycles is the true one (identity at the first).
TEST(RunSimulation, DrivesLidarsAndOdometryPerFusionCycle) {
  auto world = sim::SimWorld::from_scenario("walk_around");
  ASSERT_TRUE(world.has_value());
  SimulationParams params;
  params.duration_s = 1.0;
  params.rig.odometry_noise = false;
  ProbePipeline probe;
  std::vector<SimCycle> cycles;
  const auto n = run_simulation(*world, params, probe, [&](const SimCycle& c) {
    EXPECT_EQ(probe.finished, c.index);
    cycles.push_back(c);
  });
  ASSERT_TRUE(n.has_value()) << n.error();
  EXPECT_EQ(*n, 20U);  // 1 s at 20 Hz
  ASSERT_EQ(cycles.size(), 20U);
  EXPECT_EQ(probe.begun, 20U);
  for (std::size_t k = 0; k < cycles.size(); ++k) {
    const SimCycle& c = cycles[k];
    EXPECT_EQ(c.index, k + 1);
    EXPECT_NEAR(c.t_s, static_cast<double>(k + 1) / 20.0, 1e-12);
    EXPECT_EQ(c.stamp_ns, sim_stamp(c.t_s));
    EXPECT_EQ(probe.stamps[k], c.stamp_ns);
    const Pose2D truth = world->robot_pose(c.t_s);
    EXPECT_EQ(c.true_pose.x_m, truth.x_m);
    EXPECT_EQ(c.odometry_pose.x_m, c.true_pose.x_m);
    EXPECT_EQ(c.odometry_pose.yaw_rad, c.true_pose.yaw_rad);
    const Pose2D expected =
        k == 0 ? Pose2D{} : relative_motion(cycles[k - 1].true_pose, c.true_pose);
    EXPECT_NEAR(probe.motions[k].x_m, expected.x_m, 1e-12);
    EXPECT_NEAR(probe.motions[k].yaw_rad, expected.yaw_rad, 1e-12);
    EXPECT_GE(c.pipeline_s, 0.0);
  }
  // Lidar 0: 15 Hz from 0 s (16 scans up to 1 s); lidar 1: 15 Hz from 0.031 s (15 scans).
  std::vector<std::uint64_t> per_sensor(2, 0);
  for (const ProbePipeline::Batch& b : probe.batches) {
    ASSERT_LT(b.sensor, 2U);
    EXPECT_EQ(b.sequence, per_sensor[b.sensor]);
    const double t = (b.sensor == 0 ? 0.0 : 0.031) + static_cast<double>(b.sequence) / 15.0;
    EXPECT_NEAR(static_cast<double>(b.stamp_ns - kSimEpochNs), t * 1e9, 1e3);
    // Into the first cycle at or after the scan's time.
    EXPECT_LE(t, static_cast<double>(b.cycle + 1) / 20.0 + 1e-9);
    if (b.cycle > 0) {
      EXPECT_GT(t, static_cast<double>(b.cycle) / 20.0 + 1e-9);
    }
    EXPECT_LE(b.points, 541U);
    ++per_sensor[b.sensor];
  }
  EXPECT_EQ(per_sensor[0], 16U);
  EXPECT_EQ(per_sensor[1], 15U);
  EXPECT_EQ(max_points_per_sensor(params.rig), (std::vector<std::size_t>{541, 541}));
}

// A rate <= 0 is an error before anything runs.
TEST(RunSimulation, RejectsRatesNotAboveZero) {
  auto world = sim::SimWorld::from_scenario("walk_around");
  ASSERT_TRUE(world.has_value());
  ProbePipeline probe;
  const auto never = [](const SimCycle&) { ADD_FAILURE() << "no cycle expected"; };
  SimulationParams fusion;
  fusion.rig.fusion_rate_hz = 0.0;
  const auto a = run_simulation(*world, fusion, probe, never);
  ASSERT_FALSE(a.has_value());
  EXPECT_EQ(a.error(), "fusion rate must be > 0");
  SimulationParams lidar;
  lidar.rig.lidars[1].rate_hz = -1.0;
  const auto b = run_simulation(*world, lidar, probe, never);
  ASSERT_FALSE(b.has_value());
  EXPECT_EQ(b.error(), "lidar rate must be > 0");
  EXPECT_EQ(probe.begun, 0U);
}

// Records the tracks of every cycle of a pipeline, to score them again from the "recording".
class RecordingPipeline final : public TrackingPipeline {
 public:
  RecordingPipeline(std::unique_ptr<TrackingPipeline> inner, std::vector<TrackFrame>& frames)
      : inner_(std::move(inner)), frames_(frames) {}
  void begin() override { inner_->begin(); }
  void add_batch(const BatchHeader& h, std::span<const ObstaclePoint> p) override {
    inner_->add_batch(h, p);
  }
  void finish(MonoTimeNs stamp_ns, const Pose2D& motion) override {
    inner_->finish(stamp_ns, motion);
    TrackFrame f;
    f.stamp_ns = stamp_ns;
    for (const Track& t : inner_->tracks()) {
      f.tracks.push_back(
          LoggedTrack{t.id, t.x_m, t.y_m, t.is_moving, t.state, t.vx_mps, t.vy_mps, {}});
    }
    frames_.push_back(std::move(f));
  }
  std::span<const Track> tracks() const override { return inner_->tracks(); }

 private:
  std::unique_ptr<TrackingPipeline> inner_;
  std::vector<TrackFrame>& frames_;
};

bool same(const MotRow& a, const MotRow& b) {
  return a.gt == b.gt && a.matches == b.matches && a.misses == b.misses &&
         a.false_positives == b.false_positives && a.id_switches == b.id_switches &&
         a.fragmentations == b.fragmentations &&
         std::abs(a.distance_sum_m - b.distance_sum_m) < 1e-9;
}

// In process, the baseline runs a scenario and is scored every cycle; the same run scored from
// its recorded tracks (the safetrack-echo path, epoch = the run's time zero) gives the same
// numbers; and a second run gives the same numbers again (deterministic for a seed).
TEST(RunScenario, InProcessEqualsRecordingAndIsDeterministic) {
  RunParams params;
  params.duration_s = 6.0;
  std::vector<TrackFrame> frames;
  const PipelineFactory baseline = baseline_pipeline();
  const PipelineFactory recording = [&](std::span<const std::size_t> max_points) {
    return std::make_unique<RecordingPipeline>(baseline(max_points), frames);
  };
  auto run = run_scenario("walk_around", recording, params);
  ASSERT_TRUE(run.has_value()) << run.error();
  EXPECT_EQ(run->mot.frames, 120U);  // 6 s at 20 Hz
  EXPECT_EQ(run->mot.dynamic.objects, 2U);
  EXPECT_EQ(run->mot.statics.objects, 4U);
  ASSERT_EQ(frames.size(), 120U);
  std::vector<LidarSpec> lidars;
  for (const auto& l : params.rig.lidars) lidars.push_back(l.spec);
  auto replay = evaluate_log("walk_around", 1'000'000'000, frames, params.eval, lidars);
  ASSERT_TRUE(replay.has_value()) << replay.error();
  EXPECT_TRUE(same(run->mot.all, replay->mot.all));
  EXPECT_TRUE(same(run->mot.dynamic, replay->mot.dynamic));
  auto again = run_scenario("walk_around", baseline, params);
  ASSERT_TRUE(again.has_value());
  EXPECT_TRUE(same(run->mot.all, again->mot.all));
  EXPECT_EQ(run->mot.static_moving_frames, again->mot.static_moving_frames);
}

// The baseline tracks the walk_around person: most of their frames matched, within 0.3 m on
// average (a sanity bound for the whole chain: simulator, pipeline, frames, metrics).
TEST(RunScenario, BaselineTracksThePersonWalkingAround) {
  RunParams params;
  params.duration_s = 15.0;
  auto r = run_scenario("walk_around", baseline_pipeline(), params);
  ASSERT_TRUE(r.has_value());
  const MotRow& d = r->mot.dynamic;
  ASSERT_GT(d.gt, 400U);
  EXPECT_GT(static_cast<double>(d.matches) / static_cast<double>(d.gt), 0.9);
  EXPECT_LT(d.motp_m(), 0.3);
  EXPECT_FALSE(format_table(std::span<const ScenarioReport>(&*r, 1)).empty());
}

// An unknown scenario is an error, not a crash.
TEST(RunScenario, UnknownScenarioIsAnError) {
  auto r = run_scenario("moon_walk", baseline_pipeline(), RunParams{});
  ASSERT_FALSE(r.has_value());
  EXPECT_NE(r.error().find("unknown scenario"), std::string::npos);
}

}  // namespace
}  // namespace safetrack::eval
