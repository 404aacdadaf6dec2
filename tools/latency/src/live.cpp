#include "safetrack/tools/latency/live.hpp"

#include <unistd.h>

#include <array>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <map>
#include <string_view>
#include <thread>
#include <vector>

#include "safetrack/ipc/dds/dds.hpp"
#include "safetrack/tools/latency/report.hpp"

namespace safetrack::tools::latency {

namespace dds = ipc::dds;

std::int64_t mono_now_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

Stamps to_stamps(const dds::LatencyStampsData& l, std::int64_t taken_ns) {
  return Stamps{l.acquired_ns,  l.received_ns, l.committed_ns, l.cycle_start_ns,
                l.cycle_end_ns, l.decided_ns,  l.written_ns,   taken_ns};
}

namespace {

/// The stages of one topic's samples.
struct TopicStats {
  std::string topic;
  std::size_t samples{0};
  std::array<std::vector<std::int64_t>, kStageCount> stages;
  std::map<std::string, std::size_t> missing;  ///< stamp name -> samples without it
  /// Outputs of a cycle that took no new batch (the fallback deadline) carry the stamps of a
  /// batch an earlier output already reported: only the first output of each batch is its
  /// latency, the rest (and each sensor's first sample, which may repeat a batch from before
  /// we listened) are counted here.
  std::size_t repeated{0};
  std::map<std::uint32_t, std::int64_t> last_acquired;  ///< per sensor_index

  void add(const dds::LatencyStampsData& l, const Stamps& s) {
    if (l.acquired_ns != 0) {
      // The first sample of a sensor may itself repeat a batch from before we listened.
      auto [it, fresh] = last_acquired.try_emplace(l.sensor_index, l.acquired_ns);
      if (fresh || l.acquired_ns <= it->second) {
        ++repeated;
        return;
      }
      it->second = l.acquired_ns;
    }
    ++samples;
    for (std::size_t i = 0; i < kStageCount; ++i) {
      if (const auto d = stage_duration(s, kStages[i])) stages[i].push_back(*d);
    }
    for (const auto name : missing_stamps(s)) ++missing[std::string(name)];
  }

  std::vector<Series> series() const {
    std::vector<Series> out;
    for (std::size_t i = 0; i < kStageCount; ++i) {
      out.push_back(Series{std::string(stage_name(kStages[i])),
                           std::string(stage_label(kStages[i])), stages[i]});
    }
    return out;
  }

  std::string missing_text() const {
    std::string out;
    if (repeated > 0) {
      out += "  " + std::to_string(repeated) +
             " samples repeated an earlier sample's batch (a cycle without a new batch) or were a "
             "sensor's first: left out\n";
    }
    for (const auto& [name, n] : missing) {
      out += "  " + name + " is 0 in " + std::to_string(n) + " of " + std::to_string(samples) +
             " samples\n";
    }
    return out;
  }

  nlohmann::json to_json() const {
    nlohmann::json j;
    j["samples"] = samples;
    j["repeated_batch_samples"] = repeated;
    for (std::size_t i = 0; i < kStageCount; ++i) {
      nlohmann::json s = summary_json(summarize(stages[i]));
      s["label"] = stage_label(kStages[i]);
      j["stages"][std::string(stage_name(kStages[i]))] = s;
    }
    for (const auto& [name, n] : missing) j["missing"][name] = n;
    return j;
  }
};

template <typename Topic>
dds::DdsResult<dds::Reader<Topic>> make_reader(dds::DdsContext& ctx, const std::string& robot) {
  dds::ReaderOptions o;
  o.robot_id = robot;
  o.deadline = std::chrono::nanoseconds{0};
  o.history_depth = 64;
  return dds::Reader<Topic>::create(ctx, o);
}

struct HealthView {
  bool seen{false};
  MonoTimeNs can_written_ns{0};
  std::vector<dds::SensorHealthData> sensors;
  std::vector<std::string> names;
};

std::string health_text(const HealthView& h) {
  if (!h.seen) return "health: none received\n";
  std::string out = "health: can_written_ns " +
                    std::string(h.can_written_ns == 0 ? "0 (not filled or CAN off)" : "set") + "\n";
  char line[256];
  for (std::size_t i = 0; i < h.sensors.size(); ++i) {
    const auto& s = h.sensors[i];
    std::snprintf(line, sizeof line,
                  "  %-16s telegrams %llu fused %llu batches %llu dropped: superseded %llu ring "
                  "%llu stamp %llu\n",
                  h.names[i].c_str(), static_cast<unsigned long long>(s.telegrams),
                  static_cast<unsigned long long>(s.fused),
                  static_cast<unsigned long long>(s.batches),
                  static_cast<unsigned long long>(s.dropped_superseded),
                  static_cast<unsigned long long>(s.dropped_ring_full),
                  static_cast<unsigned long long>(s.dropped_stamp_refused));
    out += line;
  }
  return out;
}

}  // namespace

int run_live(const LiveOptions& opt, const std::atomic<bool>& stop) {
  auto ctx = dds::DdsContext::create(dds::DdsContextOptions::for_domain(opt.domain));
  if (!ctx) {
    std::fprintf(stderr, "safetrack-latency: %s\n", ctx.error().message.c_str());
    return 2;
  }
  auto safety = make_reader<dds::SafetyCommandTopic>(*ctx, opt.robot_id);
  auto tracks = make_reader<dds::TracksTopic>(*ctx, opt.robot_id);
  auto health = make_reader<dds::HealthTopic>(*ctx, opt.robot_id);
  if (!safety || !tracks || !health) {
    const auto& e = !safety ? safety.error() : !tracks ? tracks.error() : health.error();
    std::fprintf(stderr, "safetrack-latency: %s\n", e.message.c_str());
    return 2;
  }
  dds::SafetyCommandData cmd;
  dds::TracksSample tr(dds::limits::kMaxTracks, dds::limits::kMaxFootprintCells);
  dds::HealthSample hs;
  TopicStats safety_stats;
  safety_stats.topic = "safety_command";
  TopicStats tracks_stats;
  tracks_stats.topic = "tracks";
  HealthView hv;
  std::size_t historical = 0;
  const std::int64_t start = mono_now_ns();
  const std::int64_t end =
      opt.duration_s > 0 ? start + static_cast<std::int64_t>(opt.duration_s * 1e9) : 0;
  const bool tty = isatty(STDOUT_FILENO) != 0;
  std::int64_t next_refresh = start + static_cast<std::int64_t>(opt.refresh_s * 1e9);
  const auto print_all = [&](bool final_table) {
    std::string out;
    if (tty && !final_table) out += "\033[H\033[2J";
    char head[160];
    std::snprintf(head, sizeof head,
                  "safetrack-latency live: robot %s, domain %u, %.1f s, %zu commands, %zu "
                  "tracks samples\n",
                  opt.robot_id.empty() ? "(any)" : opt.robot_id.c_str(), opt.domain,
                  1e-9 * static_cast<double>(mono_now_ns() - start), safety_stats.samples,
                  tracks_stats.samples);
    out += head;
    out += "\nsafety_command:\n" + format_table(safety_stats.series());
    out += safety_stats.missing_text();
    out += "\ntracks:\n" + format_table(tracks_stats.series());
    out += tracks_stats.missing_text();
    out += "\n" + health_text(hv);
    std::fwrite(out.data(), 1, out.size(), stdout);
    std::fflush(stdout);
  };
  while (!stop.load()) {
    bool any = false;
    for (;;) {
      auto r = safety->try_take_next(cmd);
      const std::int64_t taken = mono_now_ns();
      if (!r || *r == dds::TakeResult::kNoData) break;
      any = true;
      // The transient-local command a late joiner is handed was written before we listened.
      if (cmd.latency.written_ns != 0 && cmd.latency.written_ns < start) {
        ++historical;
        continue;
      }
      safety_stats.add(cmd.latency, to_stamps(cmd.latency, taken));
    }
    for (;;) {
      auto r = tracks->try_take_next(tr);
      const std::int64_t taken = mono_now_ns();
      if (!r || *r == dds::TakeResult::kNoData) break;
      any = true;
      const auto l = tr.latency();
      if (l.written_ns != 0 && l.written_ns < start) {
        ++historical;
        continue;
      }
      tracks_stats.add(l, to_stamps(l, taken));
    }
    for (;;) {
      auto r = health->try_take_next(hs);
      if (!r || *r == dds::TakeResult::kNoData) break;
      hv.seen = true;
      hv.can_written_ns = hs.can_written_ns();
      hv.sensors.clear();
      hv.names.clear();
      for (std::size_t i = 0; i < hs.sensor_count(); ++i) {
        hv.sensors.push_back(hs.sensor(i));
        hv.names.emplace_back(hs.sensor(i).name);
      }
    }
    const std::int64_t now = mono_now_ns();
    if (end != 0 && now >= end) break;
    if (tty && now >= next_refresh) {
      print_all(false);
      next_refresh = now + static_cast<std::int64_t>(opt.refresh_s * 1e9);
    }
    // Polled: the take time is late by at most this sleep (the DDS stage includes it).
    if (!any) std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  print_all(true);
  int rc = 0;
  if (!opt.json_path.empty()) {
    nlohmann::json j;
    j["mode"] = "live";
    j["robot_id"] = opt.robot_id;
    j["domain"] = opt.domain;
    j["duration_s"] = 1e-9 * static_cast<double>(mono_now_ns() - start);
    j["historical_skipped"] = historical;
    j["safety_command"] = safety_stats.to_json();
    j["tracks"] = tracks_stats.to_json();
    j["health_can_written_ns_filled"] = hv.can_written_ns != 0;
    const std::string err = write_text_file(opt.json_path, j.dump(2) + "\n");
    if (!err.empty()) {
      std::fprintf(stderr, "safetrack-latency: %s\n", err.c_str());
      rc = 2;
    }
  }
  if (!opt.svg_path.empty()) {
    const std::string err = write_text_file(
        opt.svg_path,
        render_svg(safety_stats.series(), "safetrack-latency live: safety_command, per stage (" +
                                              std::to_string(safety_stats.samples) + " commands)"));
    if (!err.empty()) {
      std::fprintf(stderr, "safetrack-latency: %s\n", err.c_str());
      rc = 2;
    }
  }
  return rc;
}

}  // namespace safetrack::tools::latency
