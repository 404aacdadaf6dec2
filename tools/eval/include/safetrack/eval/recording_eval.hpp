#pragma once
// CLEAR-MOT of tracks against the labels of a real recording, with the rules of the public leg
// tracker benchmark (A. Leigh et al., ICRA 2015; facts in the recording's README):
//  - every scan is a frame; a hypothesis on a scan without labels is a false positive;
//  - a label belongs to the last scan recorded before it (by record time: the annotation tool
//    records a label between the scan it annotates and the next one), and that scan's header
//    stamp is the frame time; a label recorded before the first scan belongs to none;
//  - labels are in the laser frame; only the sector [sector_min_deg, sector_max_deg] of
//    atan2(y, x) in the laser frame is scored, for labels and hypotheses alike;
//  - a match is within match_distance_m of the label's point (centre gate, Hungarian).
// Tracks: for a frame at time t the first tracks output with stamp >= t is used (the output
// that can have seen the scan at the earliest); each of its tracks is moved from the output's
// stamp s back to t with its own velocity (p + v (t - s), base frame of s) and then into the
// base frame of t with the robot's odometry between s and t, and finally into the laser frame
// with the mount. Tracks counted: confirmed and coasting (tentative too on request), all of them,
// only those flagged moving, or only those flagged dynamic_candidate.
#include <cstdint>
#include <functional>
#include <istream>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "safetrack/core/expected.hpp"
#include "safetrack/core/pose2d.hpp"
#include "safetrack/eval/clear_mot.hpp"
#include "safetrack/eval/track_log.hpp"

namespace safetrack::eval {

/// A scan of the recording: when it was recorded and its header stamp (ROS time, ns).
struct RecordedScan {
  std::int64_t record_ns{0};
  std::int64_t stamp_ns{0};
};

/// A ground-truth label: record time, person id, position in the laser frame [m].
struct RecordedLabel {
  std::int64_t record_ns{0};
  std::uint32_t id{0};
  double x_m{0.0};
  double y_m{0.0};
};

enum class TrackFilter : std::uint8_t { kAll = 0, kMoving = 1, kDynamicCandidate = 2 };

struct RecordingEvalParams {
  double match_distance_m{0.75};
  double sector_min_deg{-80.0};
  double sector_max_deg{12.0};
  bool include_tentative{false};
  TrackFilter filter{TrackFilter::kAll};
};

/// The lidar's pose in the base frame (x, y, yaw).
using LaserMount = Pose2D;
/// The robot's odometry pose at a time (ns, the scans' clock).
using OdometryAt = std::function<Pose2D(std::int64_t)>;

/// Per label, the index of the scan it belongs to (the last scan recorded before it), or -1 for
/// a label recorded before every scan. `scans` in record order.
std::vector<int> assign_labels(std::span<const RecordedScan> scans,
                               std::span<const RecordedLabel> labels);

/// Whether a point of the laser frame lies in the scored sector (bounds included).
bool in_sector(double x_m, double y_m, const RecordingEvalParams& params);

/// A track of the output at `output_ns` moved to the frame time `frame_ns` and into the laser
/// frame (see the top of this file).
Pose2D track_in_laser_frame(const LoggedTrack& track, std::int64_t output_ns, std::int64_t frame_ns,
                            const OdometryAt& odometry, const LaserMount& mount);

struct RecordingEvalResult {
  MotSummary summary;
  std::uint64_t frames{0};                 ///< scans
  std::uint64_t labelled_frames{0};        ///< scans with a label in the sector
  std::uint64_t labels{0};                 ///< every label
  std::uint64_t labels_in_sector{0};       ///< of which scored
  std::uint64_t labels_before_scans{0};    ///< recorded before the first scan: not scored
  std::uint64_t duplicate_labels{0};       ///< a second label of one id on one scan: not scored
  std::uint64_t frames_without_output{0};  ///< no tracks output at or after the scan that saw it
  /// For kDynamicCandidate: no track of the log carries the field (nothing can be scored).
  bool filter_field_missing{false};
};

/// Host monotonic time -> bag time, from pairs (safetrack-replay --realtime's --time-map: each
/// served scan's host time of beam 0 and its header stamp): the offset of the nearest pair in
/// host time (the emulator runs at the recording's mean rate, so the offset drifts a little over
/// a recording; the nearest pair keeps it within one scan's jitter).
class TimeMap {
 public:
  /// Adds a pair; pairs may come in any order.
  void add(std::int64_t host_ns, std::int64_t bag_ns);
  bool empty() const { return pairs_.empty(); }
  std::int64_t to_bag(std::int64_t host_ns) const;

 private:
  std::vector<std::pair<std::int64_t, std::int64_t>> pairs_;  ///< (host, bag - host), by host
};

/// Reads the JSON lines of a time map ({"host_ns": H, "bag_stamp_ns": B} per line).
/// @return an error naming the line for a line without both fields.
Expected<TimeMap, std::string> read_time_map(std::istream& in);

/// Scores `frames` (tracks outputs in stamp order) against the labels (see the top of this file).
/// @return an error for scans out of record order.
Expected<RecordingEvalResult, std::string> evaluate_recording(std::span<const RecordedScan> scans,
                                                              std::span<const RecordedLabel> labels,
                                                              std::span<const TrackFrame> frames,
                                                              const LaserMount& mount,
                                                              const OdometryAt& odometry,
                                                              const RecordingEvalParams& params);

}  // namespace safetrack::eval
