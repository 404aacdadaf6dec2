#include "rosbag_cli.hpp"

#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "safetrack/eval/recording_eval.hpp"
#include "safetrack/eval/track_log.hpp"

namespace safetrack::eval {
namespace {

int fail(const std::string& message) {
  return replay::fail(message, "safetrack-eval");
}

const char* filter_label(TrackFilter f) {
  switch (f) {
    case TrackFilter::kAll:
      return "all";
    case TrackFilter::kMoving:
      return "moving";
    case TrackFilter::kDynamicCandidate:
      return "dynamic_candidate";
  }
  return "?";
}

}  // namespace

int run_rosbag_eval(const RosbagEvalOptions& opt) {
  auto loaded = replay::load_setup(opt.replay, opt.gt_topic);
  if (!loaded) return fail(loaded.error());
  const replay::BagContents& bag = loaded->bag;
  if (bag.labels.empty()) return fail("no decodable label on " + opt.gt_topic);

  // The tracks: from the file, or the fast replay in process through the same JSON lines.
  std::stringstream lines;
  if (opt.tracks_file.empty()) {
    auto stats = replay::run_fast_to(*loaded, lines);
    if (!stats) return fail(stats.error());
    if (!opt.tracks_out.empty()) {
      std::ofstream out(opt.tracks_out);
      out << lines.str();
      if (!out) return fail("cannot write " + opt.tracks_out);
    }
  } else {
    std::ifstream in(opt.tracks_file);
    if (!in) return fail("cannot open " + opt.tracks_file);
    lines << in.rdbuf();
  }
  auto log = read_track_log(lines);
  if (!log) return fail(log.error());
  if (!opt.time_map.empty()) {
    // Tracks of a daemon fed by safetrack-replay --realtime: host monotonic stamps.
    std::ifstream in(opt.time_map);
    if (!in) return fail("cannot open " + opt.time_map);
    auto map = read_time_map(in);
    if (!map) return fail(opt.time_map + ": " + map.error());
    if (map->empty()) return fail(opt.time_map + ": no pairs");
    for (TrackFrame& f : log->frames) {
      f.stamp_ns = map->to_bag(f.stamp_ns);
      if (f.acquired_ns != 0) f.acquired_ns = map->to_bag(f.acquired_ns);
    }
  }
  std::stable_sort(
      log->frames.begin(), log->frames.end(),
      [](const TrackFrame& a, const TrackFrame& b) { return a.stamp_ns < b.stamp_ns; });

  std::vector<RecordedScan> scans;
  for (const replay::BagScan& s : bag.scans) scans.push_back({s.record_ns, s.msg.header.stamp_ns});
  // Host monotonic stamps (a daemon's recording without --time-map) lie decades before the bag.
  if (log->frames.empty()) return fail("no tracks output in the tracks");
  if (log->frames.back().stamp_ns < scans.front().stamp_ns ||
      log->frames.front().stamp_ns > scans.back().stamp_ns) {
    return fail(
        "the tracks' stamps do not overlap the bag's scans: a daemon's recording needs "
        "--time-map (safetrack-replay --realtime writes it)");
  }
  std::vector<RecordedLabel> labels;
  for (const replay::BagLabel& l : bag.labels) {
    labels.push_back({l.record_ns, l.msg.id, l.msg.x_m, l.msg.y_m});
  }
  const replay::OdometryTimeline odometry(bag.odometry);
  const OdometryAt odometry_at = [&](std::int64_t t) { return odometry.pose_at(t); };
  const auto& m = loaded->setup.mount;
  const LaserMount mount{m.x_m, m.y_m, m.yaw_rad};

  std::vector<TrackFilter> filters;
  if (opt.filter == "every" || opt.filter == "all") filters.push_back(TrackFilter::kAll);
  if (opt.filter == "every" || opt.filter == "moving") filters.push_back(TrackFilter::kMoving);
  if (opt.filter == "every" || opt.filter == "dynamic_candidate") {
    filters.push_back(TrackFilter::kDynamicCandidate);
  }
  nlohmann::json rows = nlohmann::json::array();
  std::string table =
      fmt::format("{:<18} {:>6} {:>8} {:>11} {:>6} {:>5} {:>8} {:>6} {:>8}\n", "tracks", "frames",
                  "labelled", "matched/GT", "misses", "IDSW", "MOTP[m]", "FP", "MOTA");
  for (const TrackFilter f : filters) {
    RecordingEvalParams p;
    p.match_distance_m = opt.match_distance_m;
    p.sector_min_deg = opt.sector_min_deg;
    p.sector_max_deg = opt.sector_max_deg;
    p.include_tentative = opt.include_tentative;
    p.filter = f;
    auto r = evaluate_recording(scans, labels, log->frames, mount, odometry_at, p);
    if (!r) return fail(r.error());
    const MotRow& a = r->summary.all;
    if (r->filter_field_missing) {
      table += fmt::format(
          "{:<18} the tracks carry no \"dynamic_candidate\" field (not in this "
          "build's IDL): not scored\n",
          filter_label(f));
      rows.push_back({{"tracks", filter_label(f)}, {"missing_field", true}});
      continue;
    }
    table += fmt::format("{:<18} {:>6} {:>8} {:>11} {:>6} {:>5} {:>8.3f} {:>6} {:>7.1f}%\n",
                         filter_label(f), r->frames, r->labelled_frames,
                         fmt::format("{}/{}", a.matches, a.gt), a.misses, a.id_switches, a.motp_m(),
                         a.false_positives, 100.0 * a.mota());
    rows.push_back({{"tracks", filter_label(f)},
                    {"frames", r->frames},
                    {"labelled_frames", r->labelled_frames},
                    {"labels", r->labels},
                    {"labels_in_sector", r->labels_in_sector},
                    {"duplicate_labels", r->duplicate_labels},
                    {"frames_without_output", r->frames_without_output},
                    {"gt", a.gt},
                    {"matches", a.matches},
                    {"misses", a.misses},
                    {"id_switches", a.id_switches},
                    {"motp_m", a.motp_m()},
                    {"false_positives", a.false_positives},
                    {"mota", a.mota()}});
    if (f == filters.front()) {
      table = fmt::format(
                  "{} labels, {} in the sector {:.0f}..{:.0f} deg, {} recorded before the first "
                  "scan, {} duplicates; {} scans without a later tracks output\n",
                  r->labels, r->labels_in_sector, p.sector_min_deg, p.sector_max_deg,
                  r->labels_before_scans, r->duplicate_labels, r->frames_without_output) +
              table;
    }
  }
  if (opt.json) {
    std::cout << nlohmann::json{{"bag", opt.replay.bag},
                                {"match_distance_m", opt.match_distance_m},
                                {"include_tentative", opt.include_tentative},
                                {"rows", rows}}
                     .dump(2)
              << '\n';
  } else {
    std::cout << table;
  }
  return 0;
}

}  // namespace safetrack::eval
