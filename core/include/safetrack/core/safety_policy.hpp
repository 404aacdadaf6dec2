#pragma once
// The safety policy: which fail-safe causes (safety_decision.hpp) the daemon's cycle raises, from
// what it knows about its sensors, its robot inputs, the tracking core's overflows, its own
// timing and the clock. The daemon only gathers these facts; every judgement is here.
//
// Sensors. A sensor that has never delivered a valid batch is kWaiting; one whose newest batch is
// older than its deadline is kStale; the driver's own verdict (kBlind, kFaulted) wins over both.
// A required sensor in any state but kOk raises its cause: kWaiting -> kCauseStartup, kStale ->
// kCauseRequiredSensorStale, kBlind -> kCauseRequiredSensorBlind, kFaulted ->
// kCauseRequiredSensorFaulted. There is no grace period after the start: nothing is fresh before
// it was seen.
//
// Inputs (odometry, joint states, plan), when enabled: not seen yet -> kCauseStartup; odometry or
// joint states older than their deadline -> kCauseOdometryStale / kCauseJointStateStale (a stale
// plan is the decision's to judge: it is then absent, kCauseMissingPlan with plan_required);
// several writers -> kCauseInputConflict.
//
// Clock. Every stamp is compared with now: one more than max_stamp_lead_ms ahead is from another
// clock or a clock that jumped, and is refused (admit_stamp) before it becomes a sensor's newest
// stamp or an input's; one within the lead is clamped to now, so a lead never makes data look
// fresher than it is. A stamp ahead that reaches the policy all the same counts as stale (it says
// nothing about when the data was taken) and is reported as kStampAhead.
//
// Latency. The age of the data behind the decision is now - the oldest of the required sensors'
// newest batch stamps (the acquisition stamps the drivers give), i.e. the age of the oldest
// picture the decision relies on. Each required sensor's newest batch may be up to one scan
// period older than a fresh one (the next scan is on its way: that wait is the decision's
// detection_time_s), so a sensor whose newest batch is older than its scan_period_ns plus
// reaction_time_s means the pipeline took longer than the separation assumes ->
// kCauseLatencyExceeded. The caller passes as `now` the time just before its decision, so the
// age covers sensing, the ring, fusion, tracking and prediction.
//
// Cycle timing. Whole missed periods, and a previous cycle that took longer than its period
// (late without skipping a deadline), raise kCauseFusionOverrun.
//
// Overflows. Any cluster, track, hypothesis or association-candidate overflow in this cycle
// raises kCauseCapacityOverflow: an obstacle that never became a track is not decided on.
//
// Numerics. A non-finite value the caller found on the way to the decision raises
// kCauseNonFinite.
//
// Calibration. Each depth camera counts, every frame, the robot pixels in view (those its
// self-filter removed, plus those it left within a band just outside its padding) and the misfit
// ones among them: left in that band (the paper's metric: robot pixels the self-filter failed to
// remove), or removed but farther from the exact model surface than the depth noise allows
// (drivers/depth/self_filter.hpp). With the true camera pose only noise tails and obstacles
// touching the robot are misfits; with a wrong one the robot itself is. A CalibrationCheck per
// camera judges its frames: a frame is over when more than max_misfit_pixels are misfits, or,
// with at least min_judged_pixels robot pixels in view, more than max_misfit_fraction of them;
// clean when both are at most clear_ratio times their bound (the hysteresis); frames with too
// few robot pixels in view say nothing and change nothing. Over frames for raise_after_s in a
// row (frame stamps, nothing clean or in between) make the camera's calibration invalid; clean
// frames for clear_after_s in a row clear it. Any camera, required or not, whose calibration is
// invalid raises kCauseInvalidCalibration: its points are placed wrongly, which no other
// sensor's freshness makes up for.
//
// Pure, allocation-free, deterministic.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string_view>

#include "safetrack/core/param_archive.hpp"
#include "safetrack/core/types.hpp"

namespace safetrack {

/// The driver's own verdict on its sensor (device status, plausibility of the returns).
enum class SensorCondition : std::uint8_t {
  kOk = 0,
  kBlind,    ///< delivers, but too little to be trusted (no returns, blocked near field)
  kFaulted,  ///< the device reports an error
};

/// A sensor's state as health reports it.
enum class SensorVerdict : std::uint8_t {
  kOk = 0,
  kWaiting,     ///< no valid batch since start
  kStale,       ///< newest batch older than the deadline
  kBlind,       ///< SensorCondition::kBlind
  kFaulted,     ///< SensorCondition::kFaulted
  kStampAhead,  ///< newest stamp ahead of now beyond the allowed lead
};
std::string_view sensor_verdict_name(SensorVerdict verdict);

/// An input's state as health reports it.
enum class InputVerdict : std::uint8_t {
  kDisabled = 0,
  kOk,
  kWaiting,     ///< enabled, nothing accepted since start
  kStale,       ///< newest older than the deadline
  kStampAhead,  ///< newest stamp ahead of now beyond the allowed lead
  kConflict,    ///< several writers
};
std::string_view input_verdict_name(InputVerdict verdict);

struct CalibrationCheckParams {
  bool enabled{true};
  double max_misfit_fraction{0.01};        ///< misfit / in view above this: over
  std::uint32_t min_judged_pixels{1000};   ///< fewer in view: fraction not judged
  std::uint32_t max_misfit_pixels{20000};  ///< more misfit robot pixels than this: over
  double raise_after_s{1.0};               ///< over frames this long in a row: invalid [s]
  double clear_after_s{3.0};               ///< clean frames this long in a row: valid again [s]
  double clear_ratio{0.5};                 ///< clean: at most this times both bounds

  template <typename Archive>
  void serialize(Archive& a) {
    a("enabled", enabled, kAny,
      "judge every depth camera's misfit robot pixels (left in kinect.filter.residual_band_m, or "
      "removed farther off the model than kinect.filter.fit_tolerance_m) and raise the "
      "fail-safe cause invalid_calibration when they stay above the bounds");
    a("max_misfit_fraction", max_misfit_fraction, Bounds{0.0, 1.0, Bounds::kOpenMin},
      "a frame with more misfit robot pixels than this fraction of the robot pixels in view "
      "(removed, or left in the residual band) is over the bound (judged only with "
      "min_judged_pixels in view)");
    a("min_judged_pixels", min_judged_pixels, Bounds{1, 307200},
      "frames with fewer robot pixels in view are not judged on the fraction [pixels]");
    a("max_misfit_pixels", max_misfit_pixels, Bounds{1, 307200},
      "a frame with more misfit robot pixels than this is over the bound, however much of the "
      "robot it sees [pixels]");
    a("raise_after_s", raise_after_s, Bounds{0.0, 60.0},
      "frames over the bound for this long in a row (by their stamps) make the camera's "
      "calibration invalid: fail-safe cause invalid_calibration [s]");
    a("clear_after_s", clear_after_s, Bounds{0.0, 600.0},
      "frames at most clear_ratio times the bounds for this long in a row clear it [s]");
    a("clear_ratio", clear_ratio, Bounds{0.0, 1.0, Bounds::kOpenMin},
      "hysteresis: a frame clears only at most this times both bounds");
  }
};

/// One camera's frame as the calibration check judged it.
enum class CalibrationFrame : std::uint8_t {
  kNotJudged = 0,  ///< too few robot pixels in view (and the count bound not exceeded)
  kClean,          ///< at most clear_ratio times both bounds
  kBetween,        ///< not over, not clean
  kOver,           ///< above a bound
};

/// The run-time calibration check of one depth camera (see the header comment). Pure and
/// allocation-free; feed it every frame of the camera in stamp order.
class CalibrationCheck {
 public:
  explicit CalibrationCheck(const CalibrationCheckParams& params = {}) : params_(params) {}

  /// One frame: `in_view` robot pixels in view, `misfit` of them not fitting the model.
  /// Returns the frame's judgement; invalid() says the camera's state after it.
  CalibrationFrame update(MonoTimeNs stamp_ns, std::uint32_t in_view, std::uint32_t misfit);
  /// The frame's judgement alone, without state.
  CalibrationFrame judge(std::uint32_t in_view, std::uint32_t misfit) const;

  bool invalid() const { return invalid_; }
  std::uint32_t last_in_view() const { return last_in_view_; }
  std::uint32_t last_misfit() const { return last_misfit_; }
  /// misfit / in view of the last frame (0 without robot pixels in view).
  double last_fraction() const;
  const CalibrationCheckParams& params() const { return params_; }
  /// Since construction: frames judged (not kNotJudged), frames over, the largest misfit fraction
  /// of a judged frame, and how often the calibration became invalid.
  std::uint64_t judged_frames() const { return judged_frames_; }
  std::uint64_t over_frames() const { return over_frames_; }
  double max_fraction() const { return max_fraction_; }
  std::uint64_t raised() const { return raised_; }

 private:
  CalibrationCheckParams params_;
  bool invalid_{false};
  bool have_run_{false};  ///< a run of over (valid) or clean (invalid) frames is open
  MonoTimeNs run_start_ns_{0};
  std::uint32_t last_in_view_{0};
  std::uint32_t last_misfit_{0};
  std::uint64_t judged_frames_{0};
  std::uint64_t over_frames_{0};
  double max_fraction_{0.0};
  std::uint64_t raised_{0};
};

struct SafetyPolicyParams {
  double max_stamp_lead_ms{5.0};  ///< a stamp further ahead of now is refused [ms]
  CalibrationCheckParams calibration_check;

  template <typename Archive>
  void serialize(Archive& a) {
    a("max_stamp_lead_ms", max_stamp_lead_ms, Bounds{0.0, 100.0},
      "a sensor batch or robot input stamped further ahead of the host clock is refused "
      "(counted, named in health); one within it is taken as stamped now [ms]");
    a.nested("calibration_check", calibration_check);
  }
};

struct PolicySensor {
  bool required{true};
  bool seen{false};               ///< delivered a valid batch since start
  MonoTimeNs newest_stamp_ns{0};  ///< acquisition stamp of the newest accepted batch
  MonoTimeNs deadline_ns{0};      ///< stale when the newest batch is older
  SensorCondition condition{SensorCondition::kOk};
  /// Time between two of its scans (1 / rate_hz): how much older than a fresh one its newest
  /// batch may be without the pipeline being late [ns].
  MonoTimeNs scan_period_ns{0};
  /// Depth cameras: CalibrationCheck::invalid() after its newest frame.
  bool calibration_invalid{false};
};

struct PolicyInput {
  bool enabled{false};
  bool seen{false};           ///< a valid sample accepted since start
  MonoTimeNs stamp_ns{0};     ///< of the newest accepted sample
  MonoTimeNs deadline_ns{0};  ///< stale when the newest sample is older
  bool conflict{false};       ///< several writers of this robot's input
};

/// Overflows of the tracking core in this cycle (increments, not totals).
struct PolicyOverflows {
  std::uint64_t clusters{0};
  std::uint64_t tracks{0};
  std::uint64_t hypotheses{0};
  std::uint64_t candidates{0};
};

struct SafetyPolicyInput {
  MonoTimeNs now_ns{0};         ///< just before the decision
  double reaction_time_s{0.1};  ///< SafetyDecisionParams::reaction_time_s [s]
  std::span<const PolicySensor> sensors;
  PolicyInput odometry;
  PolicyInput joint_states;
  PolicyInput plan;
  PolicyOverflows overflows;
  std::uint64_t missed_periods{0};  ///< deadlines the cycle timer skipped before this cycle
  MonoTimeNs previous_cycle_ns{0};  ///< how long the previous cycle took
  MonoTimeNs period_ns{0};          ///< the cycle period
  bool non_finite{false};           ///< a non-finite value on the way to the decision
};

/// Overflow kinds, as bits of SafetyPolicyOutput::overflows.
enum PolicyOverflowBit : std::uint8_t {
  kOverflowClusters = 1U << 0,
  kOverflowTracks = 1U << 1,
  kOverflowHypotheses = 1U << 2,
  kOverflowCandidates = 1U << 3,
};

struct SafetyPolicyOutput {
  std::uint32_t causes{0};  ///< FailSafeCause bits
  InputVerdict odometry{InputVerdict::kDisabled};
  InputVerdict joint_states{InputVerdict::kDisabled};
  InputVerdict plan{InputVerdict::kDisabled};
  bool required_sensors_ok{false};  ///< every required sensor kOk
  /// Every required sensor kOk or still kWaiting (none lost): the CAN safety frame may carry the
  /// command (at start-up that is the fail-safe one, reason startup); false: it goes silent.
  bool cyclic_output_allowed{false};
  bool optional_sensor_down{false};  ///< an optional sensor not kOk (degraded)
  std::uint8_t overflows{0};         ///< PolicyOverflowBit of this cycle
  bool overrun_missed{false};        ///< whole periods were missed
  bool overrun_late{false};          ///< the previous cycle took longer than its period
  /// Oldest of the newest batch stamps of the sensors in state kOk: the data the decision uses
  /// (0: none).
  MonoTimeNs data_stamp_ns{0};
  /// now - the oldest newest-batch stamp of the required sensors seen (0: none seen) [ns].
  MonoTimeNs data_age_ns{0};
  std::size_t oldest_sensor{0};  ///< the required sensor behind data_age_ns
  /// The required sensor whose newest batch is older than its period + reaction_time_s (the
  /// last such one), with kCauseLatencyExceeded.
  std::size_t late_sensor{0};
  MonoTimeNs late_age_ns{0};  ///< the age of that sensor's newest batch
  /// With kCauseInvalidCalibration: the first sensor whose calibration is invalid.
  std::size_t calibration_sensor{0};
};

/// The stamp to keep for data stamped `stamp_ns` arriving at `now_ns`: nullopt when it is more
/// than `max_lead_ns` ahead (refuse it), else min(stamp_ns, now_ns).
std::optional<MonoTimeNs> admit_stamp(MonoTimeNs stamp_ns, MonoTimeNs now_ns,
                                      MonoTimeNs max_lead_ns);

/// max_stamp_lead_ms in ns.
MonoTimeNs max_stamp_lead_ns(const SafetyPolicyParams& params);

/// One cycle's verdict. `sensor_states` receives one verdict per input sensor (its size must be
/// at least input.sensors.size(); extra entries are left alone).
SafetyPolicyOutput evaluate_safety_policy(const SafetyPolicyParams& params,
                                          const SafetyPolicyInput& input,
                                          std::span<SensorVerdict> sensor_states);

}  // namespace safetrack
