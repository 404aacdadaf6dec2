#include "safetrack/eval/track_log.hpp"

#include <charconv>

#include <nlohmann/json.hpp>

namespace safetrack::eval {

using nlohmann::json;

std::optional<SimInfo> parse_sim_assumption(std::string_view text) {
  constexpr std::string_view kPrefix = "simulated robot: scenario ";
  constexpr std::string_view kAt = "monotonic ";
  if (text.substr(0, kPrefix.size()) != kPrefix) return std::nullopt;
  text.remove_prefix(kPrefix.size());
  const auto comma = text.find(',');
  const auto at = text.find(kAt);
  if (comma == std::string_view::npos || at == std::string_view::npos || comma == 0) {
    return std::nullopt;
  }
  SimInfo info;
  info.scenario = std::string(text.substr(0, comma));
  const std::string_view number = text.substr(at + kAt.size());
  const auto [end, ec] =
      std::from_chars(number.data(), number.data() + number.size(), info.epoch_ns);
  if (ec != std::errc{} || end == number.data()) return std::nullopt;
  return info;
}

namespace {

TrackState state_of(const std::string& s) {
  if (s == "tentative") return TrackState::kTentative;
  if (s == "coasting") return TrackState::kCoasting;
  return TrackState::kConfirmed;
}

}  // namespace

Expected<TrackLog, std::string> read_track_log(std::istream& in) {
  TrackLog log;
  std::string line;
  std::size_t number = 0;
  while (std::getline(in, line)) {
    ++number;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const json j = json::parse(line, nullptr, /*allow_exceptions=*/false);
    if (j.is_discarded() || !j.is_object()) {
      ++log.skipped_lines;
      continue;
    }
    const std::string topic = j.value("topic", std::string());
    if (topic == "safetrack/health") {
      if (!log.sim && j.contains("assumptions") && j["assumptions"].is_array()) {
        for (const json& a : j["assumptions"]) {
          if (!a.is_string()) continue;
          if (auto info = parse_sim_assumption(a.get<std::string>())) {
            log.sim = std::move(info);
            break;
          }
        }
      }
      continue;
    }
    if (topic != "safetrack/tracks") {
      ++log.skipped_lines;
      continue;
    }
    try {
      TrackFrame f;
      f.stamp_ns = j.at("stamp_ns").get<MonoTimeNs>();
      if (const auto l = j.find("latency"); l != j.end() && l->is_object()) {
        f.acquired_ns = l->value("acquired_ns", MonoTimeNs{0});
      }
      for (const json& t : j.at("tracks")) {
        LoggedTrack lt;
        lt.id = t.at("id").get<std::uint64_t>();
        lt.x_m = t.at("x_m").get<double>();
        lt.y_m = t.at("y_m").get<double>();
        lt.vx_mps = t.value("vx_mps", 0.0);
        lt.vy_mps = t.value("vy_mps", 0.0);
        lt.is_moving = t.value("is_moving", false);
        if (t.contains("dynamic_candidate")) {
          lt.dynamic_candidate = t.at("dynamic_candidate").get<bool>();
        }
        lt.state = state_of(t.value("state", std::string("confirmed")));
        f.tracks.push_back(lt);
      }
      log.frames.push_back(std::move(f));
    } catch (const json::exception& e) {
      return Unexpected{"line " + std::to_string(number) + ": tracks sample: " + e.what()};
    }
  }
  return log;
}

}  // namespace safetrack::eval
