#include "safetrack/eval/evaluation.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "safetrack/core/pose2d.hpp"

namespace safetrack::eval {
namespace {

constexpr MonoTimeNs kEpochNs = 1'000'000'000;  // scenario time 0 of in-process runs

MonoTimeNs to_stamp(double t_s) {
  return kEpochNs + static_cast<MonoTimeNs>(std::llround(t_s * 1e9));
}

}  // namespace

PipelineFactory full_pipeline(const FusionParams& params) {
  return make_pipeline_factory<FusionCycle>(params);
}

PipelineFactory baseline_pipeline(const FusionParams& params) {
  return make_pipeline_factory<FusionCycle>(params);
}

SimRig SimRig::demo_robot() {
  constexpr double kPi = std::numbers::pi;
  SimRig rig;
  sim::SimLidarParams p;  // 270 deg, 541 beams, 20 m, 1 cm noise
  p.beam_divergence_rad = 0.01;
  rig.lidars.push_back(Lidar{LidarSpec{{0.4, 0.3, 0.2, kPi / 4}, p}, 15.0, 0.0});
  rig.lidars.push_back(Lidar{LidarSpec{{-0.4, -0.3, 0.2, -3 * kPi / 4}, p}, 15.0, 0.031});
  return rig;
}

void score_frame(MotAccumulator& acc, std::span<const GtObject> gt, std::span<const Track> tracks,
                 bool include_tentative) {
  std::vector<Hypothesis> hyps;
  hyps.reserve(tracks.size());
  for (const Track& t : tracks) {
    if (t.state == TrackState::kTentative && !include_tentative) continue;
    hyps.push_back(Hypothesis{t.id, t.x_m, t.y_m, t.is_moving});
  }
  acc.add_frame(gt, hyps);
}

Expected<ScenarioReport, std::string> run_scenario(std::string_view scenario,
                                                   const PipelineFactory& factory,
                                                   const RunParams& params) {
  auto world = sim::SimWorld::from_scenario(scenario);
  if (!world) return Unexpected{world.error()};
  const SimRig& rig = params.rig;
  if (!(rig.fusion_rate_hz > 0.0)) return Unexpected{std::string("fusion rate must be > 0")};

  std::vector<std::unique_ptr<sim::SimLidar>> lidars;
  std::vector<LidarSpec> specs;
  std::vector<std::size_t> max_points;
  std::vector<double> next_scan_s;
  std::vector<std::uint64_t> sequence;
  std::size_t largest = 0;
  for (std::size_t i = 0; i < rig.lidars.size(); ++i) {
    const SimRig::Lidar& l = rig.lidars[i];
    if (!(l.rate_hz > 0.0)) return Unexpected{std::string("lidar rate must be > 0")};
    lidars.push_back(std::make_unique<sim::SimLidar>(*world, l.spec.mount, l.spec.params, kEpochNs,
                                                     params.seed + i));
    specs.push_back(l.spec);
    const auto beams = static_cast<std::size_t>(std::max(1, l.spec.params.beams));
    max_points.push_back(beams);
    largest = std::max(largest, beams);
    next_scan_s.push_back(l.phase_s);
    sequence.push_back(0);
  }
  std::unique_ptr<TrackingPipeline> pipeline = factory(max_points);
  sim::SimOdometry odometry(*world, rig.odometry, params.seed * 7919 + 17);
  GroundTruth truth(*world, specs, params.eval.truth);
  MotAccumulator acc(params.eval.mot);
  std::vector<ObstaclePoint> buffer(largest);

  ScenarioReport report;
  report.scenario = std::string(scenario);
  const double dt = 1.0 / rig.fusion_rate_hz;
  Pose2D last_pose;
  bool have_pose = false;
  double pipeline_s = 0.0;
  std::uint64_t cycles = 0;
  std::uint64_t scored = 0;
  std::uint64_t hypotheses = 0;
  for (std::int64_t k = 1;; ++k) {
    const double t = static_cast<double>(k) * dt;
    if (t > params.duration_s + 1e-9) break;
    // Sensor threads: every scan due by now, in order; the pipeline keeps each sensor's latest.
    const auto start = std::chrono::steady_clock::now();
    pipeline->begin();
    for (std::size_t i = 0; i < lidars.size(); ++i) {
      while (next_scan_s[i] <= t + 1e-9) {
        const MonoTimeNs stamp = to_stamp(next_scan_s[i]);
        const auto scan_start = std::chrono::steady_clock::now();
        const drivers::AcquireResult r = lidars[i]->acquire(stamp, buffer);
        const auto scan_end = std::chrono::steady_clock::now();
        pipeline_s -= std::chrono::duration<double>(scan_end - scan_start).count();
        BatchHeader h;
        h.sequence = sequence[i]++;
        h.stamp_ns = r.stamp_ns;
        h.point_count = r.point_count;
        h.sensor_index = static_cast<std::uint16_t>(i);
        h.kind = SensorKind::kLidar2D;
        pipeline->add_batch(h, std::span<const ObstaclePoint>(buffer).first(r.point_count));
        next_scan_s[i] += 1.0 / rig.lidars[i].rate_hz;
      }
    }
    const Pose2D pose = rig.odometry_noise ? odometry.pose(t) : world->robot_pose(t);
    const Pose2D motion = have_pose ? relative_motion(last_pose, pose) : Pose2D{};
    last_pose = pose;
    have_pose = true;
    pipeline->finish(to_stamp(t), motion);
    pipeline_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    ++cycles;
    if (t + 1e-9 < params.eval.skip_s) continue;
    const std::vector<GtObject>& gt = truth.at(t);
    score_frame(acc, gt, pipeline->tracks(), params.eval.include_tentative);
    for (const Track& tr : pipeline->tracks()) {
      if (tr.state != TrackState::kTentative || params.eval.include_tentative) ++hypotheses;
    }
    ++scored;
  }
  report.mot = acc.summary();
  report.hidden_object_frames = truth.hidden_object_frames();
  report.duration_s = static_cast<double>(scored) * dt;
  report.mean_tracks = scored == 0 ? 0.0 : static_cast<double>(hypotheses) / scored;
  report.pipeline_ms_per_cycle = cycles == 0 ? 0.0 : 1e3 * pipeline_s / cycles;
  return report;
}

Expected<ScenarioReport, std::string> evaluate_log(std::string_view scenario, MonoTimeNs epoch_ns,
                                                   std::span<const TrackFrame> frames,
                                                   const EvalParams& params,
                                                   std::span<const LidarSpec> lidars) {
  auto world = sim::SimWorld::from_scenario(scenario);
  if (!world) return Unexpected{world.error()};
  GroundTruth truth(*world, lidars, params.truth);
  MotAccumulator acc(params.mot);
  ScenarioReport report;
  report.scenario = std::string(scenario);
  std::uint64_t hypotheses = 0;
  std::uint64_t scored = 0;
  double first_t = 0.0;
  double last_t = 0.0;
  std::vector<Hypothesis> hyps;
  for (const TrackFrame& f : frames) {
    const double t = 1e-9 * static_cast<double>(f.stamp_ns - epoch_ns);
    if (t < 0.0 || t + 1e-9 < params.skip_s) continue;
    hyps.clear();
    for (const LoggedTrack& lt : f.tracks) {
      if (lt.state == TrackState::kTentative && !params.include_tentative) continue;
      hyps.push_back(Hypothesis{lt.id, lt.x_m, lt.y_m, lt.is_moving});
    }
    acc.add_frame(truth.at(t), hyps);
    hypotheses += hyps.size();
    if (scored == 0) first_t = t;
    last_t = t;
    ++scored;
  }
  if (scored == 0) {
    return Unexpected{std::string(
        "no tracks frame at or after scenario time 0 (is the epoch right? tracks stamps are "
        "monotonic ns)")};
  }
  report.mot = acc.summary();
  report.hidden_object_frames = truth.hidden_object_frames();
  report.duration_s = last_t - first_t;
  report.mean_tracks = static_cast<double>(hypotheses) / scored;
  return report;
}

std::string format_table(std::span<const ScenarioReport> reports) {
  std::string out = fmt::format(
      "{:<14} {:<8} {:<8} {:>4} {:>7} {:>7} {:>7} {:>5} {:>5} {:>6} {:>6} {:>6} {:>3} {:>3}  {}\n",
      "scenario", "method", "class", "obj", "GT", "MOTA", "MOTP_m", "IDSW", "FRAG", "FP", "FP_on",
      "FN", "MT", "ML", "static moving: frames / longest run");
  for (const ScenarioReport& r : reports) {
    const MotSummary& m = r.mot;
    for (const auto& [name, row] : {std::pair{"dynamic", &m.dynamic},
                                    std::pair{"static", &m.statics}, std::pair{"all", &m.all}}) {
      std::string extra;
      if (std::string_view(name) == "static") {
        extra = fmt::format("{} / {}", m.static_moving_frames, m.static_longest_moving_run);
        if (m.static_longest_moving_run > 0) {
          extra += fmt::format(" (object {})", m.static_longest_run_object);
        }
      }
      out += fmt::format(
          "{:<14} {:<8} {:<8} {:>4} {:>7} {:>7.3f} {:>7.3f} {:>5} {:>5} {:>6} {:>6} {:>6} {:>3} "
          "{:>3}  {}\n",
          r.scenario, r.method.empty() ? "-" : r.method, name, row->objects, row->gt, row->mota(),
          row->motp_m(), row->id_switches, row->fragmentations, row->false_positives,
          row->false_positives_on_objects, row->misses, row->mostly_tracked, row->mostly_lost,
          extra);
    }
  }
  return out;
}

std::string format_json(std::span<const ScenarioReport> reports, const EvalParams& params) {
  using nlohmann::json;
  auto row_json = [](const MotRow& r) {
    return json{{"objects", r.objects},
                {"gt", r.gt},
                {"matches", r.matches},
                {"mota", r.mota()},
                {"motp_m", r.motp_m()},
                {"id_switches", r.id_switches},
                {"fragmentations", r.fragmentations},
                {"false_positives", r.false_positives},
                {"false_positives_on_objects", r.false_positives_on_objects},
                {"misses", r.misses},
                {"mostly_tracked", r.mostly_tracked},
                {"mostly_lost", r.mostly_lost}};
  };
  json scenarios = json::array();
  for (const ScenarioReport& r : reports) {
    scenarios.push_back({{"scenario", r.scenario},
                         {"method", r.method},
                         {"frames", r.mot.frames},
                         {"duration_s", r.duration_s},
                         {"mean_tracks", r.mean_tracks},
                         {"pipeline_ms_per_cycle", r.pipeline_ms_per_cycle},
                         {"hidden_object_frames", r.hidden_object_frames},
                         {"dont_care_matches", r.mot.dont_care_matches},
                         {"dont_care_false_positives", r.mot.dont_care_false_positives},
                         {"dynamic", row_json(r.mot.dynamic)},
                         {"static", row_json(r.mot.statics)},
                         {"all", row_json(r.mot.all)},
                         {"static_moving_frames", r.mot.static_moving_frames},
                         {"static_longest_moving_run", r.mot.static_longest_moving_run},
                         {"static_longest_run_object", r.mot.static_longest_run_object}});
  }
  const json settings{
      {"match_distance_m", params.mot.match_distance_m},
      {"matching", params.mot.matching == Matching::kHungarian ? "hungarian" : "greedy"},
      {"gate", params.mot.gate == Gate::kFootprint ? "footprint" : "centre"},
      {"include_tentative", params.include_tentative},
      {"region_half_m", params.truth.region_half_m},
      {"min_visible_hits", params.truth.min_visible_hits},
      {"skip_s", params.skip_s}};
  return json{{"settings", settings}, {"scenarios", std::move(scenarios)}}.dump(2);
}

}  // namespace safetrack::eval
