#pragma once
// The start-up calibration check: a depth camera whose config says kinect.calibration.required
// must have a calibration report (written by safetrack-calibrate, docs/BRIEF's shared format):
//
//   safetrack_calibration_report: 1
//   camera: <sensor name>
//   result: accepted | refused
//   reason: <text, empty when accepted>
//   mount: {x_m: .., y_m: .., z_m: .., yaw_deg: .., pitch_deg: ..}   # the config's mount form
//   metrics: {...}                                                  # not judged here
//
// The daemon refuses to start (configuration error, exit 2) when the report is missing,
// unreadable, not a report of this format, for another camera, not accepted, or its mount differs
// from the config's: every key of the sensor's `mount` plus `pitch_deg` (kinect.pitch_deg) must
// be in the report's mount with the same value (within kMountTolerance), and the report's mount
// may have no other key (a pose the config cannot express is not the config's pose).
#include <filesystem>
#include <string>

#include "safetrack/daemon/config.hpp"

namespace safetrack::daemon {

/// Largest difference of a mount value between report and config still taken as equal (the
/// report's numbers pasted into the config may be rounded in the last printed digit) [m or deg].
inline constexpr double kMountTolerance = 1e-6;

/// Every refused report of `config`'s depth cameras with calibration.required; empty: all good.
/// Relative report paths resolve against `config_dir` (the config file's folder).
ConfigErrors check_calibration_reports(const Config& config,
                                       const std::filesystem::path& config_dir);

/// One camera's check (the path is resolved by the caller); empty string: accepted, else why not.
std::string check_calibration_report(const SensorConfig& sensor, const KinectConfig& kinect,
                                     const std::filesystem::path& report);

}  // namespace safetrack::daemon
