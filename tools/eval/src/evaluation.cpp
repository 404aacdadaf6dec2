#include "safetrack/eval/evaluation.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

namespace safetrack::eval {

PipelineFactory full_pipeline(const FusionParams& params) {
  return make_pipeline_factory<FusionCycle>(params);
}

PipelineFactory baseline_pipeline(const FusionParams& params) {
  return make_pipeline_factory<FusionCycle>(params);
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
  std::vector<LidarSpec> specs;
  for (const SimRig::Lidar& l : rig.lidars) specs.push_back(l.spec);
  std::unique_ptr<TrackingPipeline> pipeline = factory(max_points_per_sensor(rig));
  GroundTruth truth(*world, specs, params.eval.truth);
  MotAccumulator acc(params.eval.mot);

  double pipeline_s = 0.0;
  std::uint64_t scored = 0;
  std::uint64_t hypotheses = 0;
  const auto cycles =
      run_simulation(*world, SimulationParams{params.duration_s, params.seed, rig}, *pipeline,
                     [&](const SimCycle& c) {
                       pipeline_s += c.pipeline_s;
                       if (c.t_s + 1e-9 < params.eval.skip_s) return;
                       const std::vector<GtObject>& gt = truth.at(c.t_s);
                       score_frame(acc, gt, pipeline->tracks(), params.eval.include_tentative);
                       for (const Track& tr : pipeline->tracks()) {
                         if (tr.state != TrackState::kTentative || params.eval.include_tentative) {
                           ++hypotheses;
                         }
                       }
                       ++scored;
                     });
  if (!cycles) return Unexpected{cycles.error()};

  ScenarioReport report;
  report.scenario = std::string(scenario);
  report.mot = acc.summary();
  report.hidden_object_frames = truth.hidden_object_frames();
  report.duration_s = static_cast<double>(scored) * (1.0 / rig.fusion_rate_hz);
  report.mean_tracks = scored == 0 ? 0.0 : static_cast<double>(hypotheses) / scored;
  report.pipeline_ms_per_cycle = *cycles == 0 ? 0.0 : 1e3 * pipeline_s / *cycles;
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
