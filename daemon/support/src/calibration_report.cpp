#include "safetrack/daemon/calibration_report.hpp"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>
#include <string_view>
#include <type_traits>
#include <utility>
#include <variant>
#include <vector>

namespace safetrack::daemon {
namespace {

/// The numeric keys of a Params struct and their values, in declaration order (the config's
/// mount form, whatever keys MountConfig has).
struct NumberFields {
  std::vector<std::pair<std::string, double>> fields;

  template <typename T, typename... Rest>
  void operator()(std::string_view key, T& value, Rest&&... /*bounds, description, rule*/) {
    if constexpr (std::is_arithmetic_v<T>) fields.emplace_back(std::string(key), value);
  }
  template <typename T>
  void nested(std::string_view /*key*/, T& /*params*/) {}
};

std::string scalar_text(const YAML::Node& n) {
  return n && n.IsScalar() ? n.as<std::string>() : std::string();
}

}  // namespace

std::string check_calibration_report(const SensorConfig& sensor, const KinectConfig& kinect,
                                     const std::filesystem::path& report) {
  std::error_code ec;
  if (!std::filesystem::exists(report, ec)) {
    return fmt::format("calibration report '{}' not found (run safetrack-calibrate)",
                       report.string());
  }
  std::ifstream in(report);
  if (!in || !std::filesystem::is_regular_file(report, ec)) {
    return fmt::format("calibration report '{}' cannot be read", report.string());
  }
  std::stringstream text;
  text << in.rdbuf();
  if (in.bad()) return fmt::format("calibration report '{}' cannot be read", report.string());
  YAML::Node doc;
  try {
    doc = YAML::Load(text.str());
  } catch (const YAML::Exception& e) {
    return fmt::format("calibration report '{}' is not YAML: {}", report.string(), e.what());
  }
  const std::string where = fmt::format("calibration report '{}'", report.string());
  try {
    if (!doc.IsMap() || !doc["safetrack_calibration_report"] ||
        scalar_text(doc["safetrack_calibration_report"]) != "1") {
      return where + " is not a safetrack calibration report (safetrack_calibration_report: 1)";
    }
    const std::string camera = scalar_text(doc["camera"]);
    if (camera != sensor.name) {
      return fmt::format("{} is for camera '{}', not '{}'", where, camera, sensor.name);
    }
    const std::string result = scalar_text(doc["result"]);
    if (result != "accepted") {
      const std::string reason = scalar_text(doc["reason"]);
      return fmt::format("{}: result is '{}', not 'accepted'{}", where, result,
                         reason.empty() ? "" : " (reason: " + reason + ")");
    }
    const YAML::Node mount = doc["mount"];
    if (!mount || !mount.IsMap()) return where + " has no mount";
    NumberFields expected;
    MountConfig m = sensor.mount;
    m.serialize(expected);
    // The camera's tilt is kinect.pitch_deg (unless the mount form itself gains a pitch_deg).
    if (std::none_of(expected.fields.begin(), expected.fields.end(),
                     [](const auto& f) { return f.first == "pitch_deg"; })) {
      expected.fields.emplace_back("pitch_deg", kinect.pitch_deg);
    }
    std::map<std::string, bool> known;
    for (const auto& [key, value] : expected.fields) {
      known[key] = true;
      const YAML::Node v = mount[key];
      if (!v || !v.IsScalar()) {
        return fmt::format("{}: mount.{} is missing (the config's is {})", where, key, value);
      }
      const double got = v.as<double>();
      if (!std::isfinite(got) || std::abs(got - value) > kMountTolerance) {
        return fmt::format(
            "{}: mount.{} is {} in the report but {} in the config: the config's mount is not the "
            "calibrated one",
            where, key, got, value);
      }
    }
    for (const auto& item : mount) {
      const std::string key = item.first.as<std::string>();
      if (!known.contains(key)) {
        return fmt::format("{}: mount.{} is not a key of the config's mount", where, key);
      }
    }
  } catch (const YAML::Exception& e) {
    return fmt::format("{} is malformed: {}", where, e.what());
  }
  return {};
}

ConfigErrors check_calibration_reports(const Config& config,
                                       const std::filesystem::path& config_dir) {
  ConfigErrors errors;
  const auto refuse = [&errors](std::string key, std::string message) {
    ConfigError e;
    e.kind = ConfigErrorKind::kInconsistent;
    e.path = std::move(key);
    e.message = std::move(message);
    errors.push_back(std::move(e));
  };
  for (std::size_t i = 0; i < config.sensors.size(); ++i) {
    const SensorConfig& s = config.sensors[i];
    const auto* k = std::get_if<KinectConfig>(&s.driver);
    if (k == nullptr || !k->calibration.required) continue;
    const std::string key = fmt::format("sensors[{}].kinect.calibration.report", i);
    if (k->calibration.report.empty()) {
      refuse(key, fmt::format("camera '{}': calibration.required is true but no report is named",
                              s.name));
      continue;
    }
    std::filesystem::path path = k->calibration.report;
    if (path.is_relative()) path = config_dir / path;
    if (std::string why = check_calibration_report(s, *k, path.lexically_normal()); !why.empty()) {
      refuse(key,
             fmt::format("camera '{}' must be calibrated (calibration.required): {}", s.name, why));
    }
  }
  return errors;
}

}  // namespace safetrack::daemon
