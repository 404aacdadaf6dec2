#include "safetrack/core/safety_policy.hpp"

#include <algorithm>
#include <cmath>

#include "safetrack/core/safety_decision.hpp"

namespace safetrack {

std::string_view sensor_verdict_name(SensorVerdict verdict) {
  switch (verdict) {
    case SensorVerdict::kOk:
      return "ok";
    case SensorVerdict::kWaiting:
      return "waiting";
    case SensorVerdict::kStale:
      return "stale";
    case SensorVerdict::kBlind:
      return "blind";
    case SensorVerdict::kFaulted:
      return "faulted";
    case SensorVerdict::kStampAhead:
      return "stamp_ahead";
  }
  return "unknown";
}

std::string_view input_verdict_name(InputVerdict verdict) {
  switch (verdict) {
    case InputVerdict::kDisabled:
      return "disabled";
    case InputVerdict::kOk:
      return "ok";
    case InputVerdict::kWaiting:
      return "waiting";
    case InputVerdict::kStale:
      return "stale";
    case InputVerdict::kStampAhead:
      return "stamp_ahead";
    case InputVerdict::kConflict:
      return "conflict";
  }
  return "unknown";
}

std::optional<MonoTimeNs> admit_stamp(MonoTimeNs stamp_ns, MonoTimeNs now_ns,
                                      MonoTimeNs max_lead_ns) {
  // Written so that no stamp, however far ahead, can overflow the comparison.
  if (stamp_ns > now_ns && stamp_ns - now_ns > max_lead_ns) return std::nullopt;
  return stamp_ns < now_ns ? stamp_ns : now_ns;
}

MonoTimeNs max_stamp_lead_ns(const SafetyPolicyParams& params) {
  return static_cast<MonoTimeNs>(std::llround(params.max_stamp_lead_ms * 1e6));
}

namespace {

bool ahead(MonoTimeNs stamp_ns, MonoTimeNs now_ns, MonoTimeNs max_lead_ns) {
  return stamp_ns > now_ns && stamp_ns - now_ns > max_lead_ns;
}

/// now - stamp, never negative (a stamp within the lead counts as now).
MonoTimeNs age(MonoTimeNs stamp_ns, MonoTimeNs now_ns) {
  return stamp_ns < now_ns ? now_ns - stamp_ns : 0;
}

SensorVerdict judge(const PolicySensor& s, MonoTimeNs now_ns, MonoTimeNs max_lead_ns) {
  // The driver's verdict wins: a blind sensor's fresh batches say nothing about its sector.
  if (s.condition == SensorCondition::kFaulted) return SensorVerdict::kFaulted;
  if (s.condition == SensorCondition::kBlind) return SensorVerdict::kBlind;
  if (!s.seen) return SensorVerdict::kWaiting;
  if (ahead(s.newest_stamp_ns, now_ns, max_lead_ns)) return SensorVerdict::kStampAhead;
  if (age(s.newest_stamp_ns, now_ns) > s.deadline_ns) return SensorVerdict::kStale;
  return SensorVerdict::kOk;
}

InputVerdict judge(const PolicyInput& in, MonoTimeNs now_ns, MonoTimeNs max_lead_ns) {
  if (!in.enabled) return InputVerdict::kDisabled;
  // A conflict first: with two writers even a fresh sample may be the other robot's.
  if (in.conflict) return InputVerdict::kConflict;
  if (!in.seen) return InputVerdict::kWaiting;
  if (ahead(in.stamp_ns, now_ns, max_lead_ns)) return InputVerdict::kStampAhead;
  if (age(in.stamp_ns, now_ns) > in.deadline_ns) return InputVerdict::kStale;
  return InputVerdict::kOk;
}

std::uint32_t sensor_cause(SensorVerdict v) {
  switch (v) {
    case SensorVerdict::kOk:
      return 0;
    case SensorVerdict::kWaiting:
      return kCauseStartup;
    case SensorVerdict::kStale:
    case SensorVerdict::kStampAhead:
      return kCauseRequiredSensorStale;
    case SensorVerdict::kBlind:
      return kCauseRequiredSensorBlind;
    case SensorVerdict::kFaulted:
      return kCauseRequiredSensorFaulted;
  }
  return kCauseRequiredSensorFaulted;
}

/// `stale_cause`: the cause of a stale (or ahead) sample; 0 when staleness is not the policy's.
std::uint32_t input_cause(InputVerdict v, std::uint32_t stale_cause) {
  switch (v) {
    case InputVerdict::kDisabled:
    case InputVerdict::kOk:
      return 0;
    case InputVerdict::kWaiting:
      return kCauseStartup;
    case InputVerdict::kStale:
    case InputVerdict::kStampAhead:
      return stale_cause;
    case InputVerdict::kConflict:
      return kCauseInputConflict;
  }
  return kCauseInputConflict;
}

}  // namespace

CalibrationFrame CalibrationCheck::judge(std::uint32_t in_view, std::uint32_t misfit) const {
  const auto seen = static_cast<double>(in_view);
  const bool judged_fraction = seen >= static_cast<double>(params_.min_judged_pixels);
  const double fraction = seen > 0.0 ? static_cast<double>(misfit) / seen : 0.0;
  const auto misfit_px = static_cast<double>(misfit);
  if (misfit_px > static_cast<double>(params_.max_misfit_pixels) ||
      (judged_fraction && fraction > params_.max_misfit_fraction)) {
    return CalibrationFrame::kOver;
  }
  if (!judged_fraction) return CalibrationFrame::kNotJudged;
  const bool clean =
      misfit_px <= params_.clear_ratio * static_cast<double>(params_.max_misfit_pixels) &&
      fraction <= params_.clear_ratio * params_.max_misfit_fraction;
  return clean ? CalibrationFrame::kClean : CalibrationFrame::kBetween;
}

CalibrationFrame CalibrationCheck::update(MonoTimeNs stamp_ns, std::uint32_t in_view,
                                          std::uint32_t misfit) {
  last_in_view_ = in_view;
  last_misfit_ = misfit;
  if (!params_.enabled) {
    invalid_ = false;
    have_run_ = false;
    return CalibrationFrame::kNotJudged;
  }
  const CalibrationFrame f = judge(in_view, misfit);
  if (f == CalibrationFrame::kNotJudged) return f;  // no evidence either way: nothing changes
  ++judged_frames_;
  if (f == CalibrationFrame::kOver) ++over_frames_;
  max_fraction_ = std::max(max_fraction_, last_fraction());
  // The run that would change the state: over frames while valid, clean ones while invalid.
  const bool towards_change =
      invalid_ ? f == CalibrationFrame::kClean : f == CalibrationFrame::kOver;
  if (!towards_change) {
    have_run_ = false;
    return f;
  }
  if (!have_run_) {
    have_run_ = true;
    run_start_ns_ = stamp_ns;
  }
  const double run_s = 1e-9 * static_cast<double>(stamp_ns - run_start_ns_);
  if (run_s >= (invalid_ ? params_.clear_after_s : params_.raise_after_s)) {
    invalid_ = !invalid_;
    if (invalid_) ++raised_;
    have_run_ = false;
  }
  return f;
}

double CalibrationCheck::last_fraction() const {
  return last_in_view_ > 0 ? static_cast<double>(last_misfit_) / last_in_view_ : 0.0;
}

SafetyPolicyOutput evaluate_safety_policy(const SafetyPolicyParams& params,
                                          const SafetyPolicyInput& input,
                                          std::span<SensorVerdict> sensor_states) {
  SafetyPolicyOutput out;
  const MonoTimeNs now = input.now_ns;
  const MonoTimeNs lead = max_stamp_lead_ns(params);
  out.required_sensors_ok = true;
  out.cyclic_output_allowed = true;
  bool have_oldest = false;
  MonoTimeNs oldest_required = 0;
  bool late = false;  ///< a required sensor's newest batch older than its period + reaction
  bool any_required = false;
  bool any_ok = false;
  std::uint32_t optional_causes = 0;  ///< what the optional sensors' states would cause
  for (std::size_t i = 0; i < input.sensors.size(); ++i) {
    const PolicySensor& s = input.sensors[i];
    const SensorVerdict v = judge(s, now, lead);
    if (i < sensor_states.size()) sensor_states[i] = v;
    if (s.calibration_invalid) {
      if ((out.causes & kCauseInvalidCalibration) == 0) out.calibration_sensor = i;
      out.causes |= kCauseInvalidCalibration;
    }
    any_required = any_required || s.required;
    any_ok = any_ok || v == SensorVerdict::kOk;
    if (!s.required) optional_causes |= sensor_cause(v);
    if (v == SensorVerdict::kOk &&
        (out.data_stamp_ns == 0 || s.newest_stamp_ns < out.data_stamp_ns)) {
      out.data_stamp_ns = s.newest_stamp_ns;
    }
    if (s.required) {
      out.causes |= sensor_cause(v);
      if (v != SensorVerdict::kOk) out.required_sensors_ok = false;
      if (v != SensorVerdict::kOk && v != SensorVerdict::kWaiting) {
        out.cyclic_output_allowed = false;
      }
      // A stamp ahead tells nothing about the data's age; it is already a cause above.
      if (s.seen && v != SensorVerdict::kStampAhead) {
        if (!have_oldest || s.newest_stamp_ns < oldest_required) {
          have_oldest = true;
          oldest_required = s.newest_stamp_ns;
          out.oldest_sensor = i;
        }
        // Compared in seconds as configured; NaN or a negative bound cannot pass.
        const double beyond_period_s =
            1e-9 * static_cast<double>(age(s.newest_stamp_ns, now) - s.scan_period_ns);
        if (!(beyond_period_s <= input.reaction_time_s)) {
          late = true;
          out.late_sensor = i;
          out.late_age_ns = age(s.newest_stamp_ns, now);
        }
      }
    } else if (v != SensorVerdict::kOk) {
      out.optional_sensor_down = true;
    }
  }
  if (input.sensors.empty()) {
    out.required_sensors_ok = false;  // nothing sees anything
    out.cyclic_output_allowed = false;
    out.causes |= kCauseRequiredSensorStale;
  }
  // Without a required sensor, the optional ones must not all be down: with none ok, nothing is
  // seen, and an empty grid would be RUN. Their causes then stand for the required ones'.
  if (!any_required && !input.sensors.empty() && !any_ok) {
    out.causes |= optional_causes;
    out.cyclic_output_allowed = (optional_causes & ~kCauseStartup) == 0;
  }

  if (have_oldest) out.data_age_ns = age(oldest_required, now);
  if (late) out.causes |= kCauseLatencyExceeded;

  out.odometry = judge(input.odometry, now, lead);
  out.joint_states = judge(input.joint_states, now, lead);
  out.plan = judge(input.plan, now, lead);
  out.causes |= input_cause(out.odometry, kCauseOdometryStale);
  out.causes |= input_cause(out.joint_states, kCauseJointStateStale);
  out.causes |= input_cause(out.plan, 0U);

  out.overrun_missed = input.missed_periods > 0;
  out.overrun_late = input.period_ns > 0 && input.previous_cycle_ns > input.period_ns;
  if (out.overrun_missed || out.overrun_late) out.causes |= kCauseFusionOverrun;

  const PolicyOverflows& o = input.overflows;
  if (o.clusters > 0) out.overflows |= kOverflowClusters;
  if (o.tracks > 0) out.overflows |= kOverflowTracks;
  if (o.hypotheses > 0) out.overflows |= kOverflowHypotheses;
  if (o.candidates > 0) out.overflows |= kOverflowCandidates;
  if (out.overflows != 0) out.causes |= kCauseCapacityOverflow;

  if (input.non_finite) out.causes |= kCauseNonFinite;
  return out;
}

}  // namespace safetrack
