#include "safetrack/eval/recording_eval.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <iterator>
#include <numbers>
#include <set>
#include <string>

#include <nlohmann/json.hpp>

namespace safetrack::eval {

std::vector<int> assign_labels(std::span<const RecordedScan> scans,
                               std::span<const RecordedLabel> labels) {
  std::vector<int> out;
  out.reserve(labels.size());
  for (const RecordedLabel& l : labels) {
    // The last scan recorded strictly before the label.
    const auto it =
        std::lower_bound(scans.begin(), scans.end(), l.record_ns,
                         [](const RecordedScan& s, std::int64_t t) { return s.record_ns < t; });
    out.push_back(static_cast<int>(it - scans.begin()) - 1);
  }
  return out;
}

bool in_sector(double x_m, double y_m, const RecordingEvalParams& params) {
  const double deg = std::atan2(y_m, x_m) * 180.0 / std::numbers::pi;
  return deg >= params.sector_min_deg && deg <= params.sector_max_deg;
}

Pose2D track_in_laser_frame(const LoggedTrack& track, std::int64_t output_ns, std::int64_t frame_ns,
                            const OdometryAt& odometry, const LaserMount& mount) {
  const double dt = 1e-9 * static_cast<double>(frame_ns - output_ns);
  // Where the track was at the frame time, in the base frame of the output.
  const Pose2D at_output{track.x_m + track.vx_mps * dt, track.y_m + track.vy_mps * dt, 0.0};
  // Into the base frame of the frame time: T_frame_output = pose(frame)^-1 * pose(output).
  const Pose2D T_frame_output = relative_motion(odometry(frame_ns), odometry(output_ns));
  const Pose2D in_base = compose(T_frame_output, at_output);
  return compose(inverse(mount), in_base);
}

void TimeMap::add(std::int64_t host_ns, std::int64_t bag_ns) {
  const std::pair<std::int64_t, std::int64_t> p{host_ns, bag_ns - host_ns};
  pairs_.insert(std::upper_bound(pairs_.begin(), pairs_.end(), p), p);
}

namespace {
// A daemon's acquisition stamps come from its driver's clock model and the time map pairs the
// served scans' times: a few milliseconds apart at most, against 100 ms and more between scans.
constexpr std::int64_t kAcquiredToleranceNs = 5'000'000;
}  // namespace

std::int64_t TimeMap::to_bag(std::int64_t host_ns) const {
  if (pairs_.empty()) return host_ns;
  auto it = std::lower_bound(pairs_.begin(), pairs_.end(), std::pair{host_ns, INT64_MIN});
  if (it == pairs_.end()) return host_ns + pairs_.back().second;
  if (it != pairs_.begin() && host_ns - std::prev(it)->first < it->first - host_ns) --it;
  return host_ns + it->second;
}

Expected<TimeMap, std::string> read_time_map(std::istream& in) {
  TimeMap map;
  std::string line;
  std::size_t number = 0;
  while (std::getline(in, line)) {
    ++number;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const nlohmann::json j = nlohmann::json::parse(line, nullptr, false);
    if (j.is_discarded() || !j.is_object() || !j.contains("host_ns") ||
        !j.contains("bag_stamp_ns") || !j["host_ns"].is_number_integer() ||
        !j["bag_stamp_ns"].is_number_integer()) {
      return Unexpected{"time map line " + std::to_string(number) +
                        ": expected {\"host_ns\": N, \"bag_stamp_ns\": N}"};
    }
    map.add(j["host_ns"].get<std::int64_t>(), j["bag_stamp_ns"].get<std::int64_t>());
  }
  return map;
}

Expected<RecordingEvalResult, std::string> evaluate_recording(std::span<const RecordedScan> scans,
                                                              std::span<const RecordedLabel> labels,
                                                              std::span<const TrackFrame> frames,
                                                              const LaserMount& mount,
                                                              const OdometryAt& odometry,
                                                              const RecordingEvalParams& params) {
  for (std::size_t i = 1; i < scans.size(); ++i) {
    if (scans[i].record_ns < scans[i - 1].record_ns) {
      return Unexpected{"scan " + std::to_string(i) + " is recorded before the one before it"};
    }
  }
  RecordingEvalResult r;
  r.frames = scans.size();
  r.labels = labels.size();
  // Labels per scan.
  const std::vector<int> owner = assign_labels(scans, labels);
  std::vector<std::vector<GtObject>> gt(scans.size());
  for (std::size_t k = 0; k < labels.size(); ++k) {
    if (owner[k] < 0) {
      ++r.labels_before_scans;
      continue;
    }
    const RecordedLabel& l = labels[k];
    if (!in_sector(l.x_m, l.y_m, params)) continue;
    std::vector<GtObject>& objects = gt[static_cast<std::size_t>(owner[k])];
    if (std::any_of(objects.begin(), objects.end(),
                    [&](const GtObject& o) { return o.id == l.id; })) {
      ++r.duplicate_labels;
      continue;
    }
    GtObject o;
    o.id = l.id;
    o.cls = ObjectClass::kDynamic;
    o.x_m = l.x_m;
    o.y_m = l.y_m;
    objects.push_back(o);
    ++r.labels_in_sector;
  }

  bool field_seen = false;
  for (const TrackFrame& f : frames) {
    for (const LoggedTrack& t : f.tracks)
      field_seen = field_seen || t.dynamic_candidate.has_value();
  }
  r.filter_field_missing = params.filter == TrackFilter::kDynamicCandidate && !field_seen;

  MotParams mot;
  mot.match_distance_m = params.match_distance_m;
  mot.gate = Gate::kCentre;
  mot.matching = Matching::kHungarian;
  MotAccumulator acc(mot);
  std::vector<Hypothesis> hyps;
  for (std::size_t i = 0; i < scans.size(); ++i) {
    const std::int64_t t = scans[i].stamp_ns;
    if (!gt[i].empty()) ++r.labelled_frames;
    hyps.clear();
    // The first output at or after the scan that has seen it (its newest batch is this scan or
    // a later one): an output in between, predicted from the previous scan, says what the
    // tracker knew before the scan arrived, which is the latency, not the tracking error. An
    // output that does not name its newest batch counts from its stamp alone.
    auto it = std::lower_bound(
        frames.begin(), frames.end(), t,
        [](const TrackFrame& f, std::int64_t stamp) { return f.stamp_ns < stamp; });
    while (it != frames.end() && it->acquired_ns != 0 &&
           it->acquired_ns < t - kAcquiredToleranceNs) {
      ++it;
    }
    if (it == frames.end()) {
      ++r.frames_without_output;
    } else {
      std::set<std::uint64_t> ids;
      for (const LoggedTrack& track : it->tracks) {
        if (track.state == TrackState::kTentative && !params.include_tentative) continue;
        if (params.filter == TrackFilter::kMoving && !track.is_moving) continue;
        if (params.filter == TrackFilter::kDynamicCandidate &&
            !track.dynamic_candidate.value_or(false)) {
          continue;
        }
        if (!ids.insert(track.id).second) continue;  // one hypothesis per id
        const Pose2D p = track_in_laser_frame(track, it->stamp_ns, t, odometry, mount);
        if (!in_sector(p.x_m, p.y_m, params)) continue;
        hyps.push_back({track.id, p.x_m, p.y_m, track.is_moving});
      }
    }
    acc.add_frame(gt[i], hyps);
  }
  r.summary = acc.summary();
  return r;
}

}  // namespace safetrack::eval
