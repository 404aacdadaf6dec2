#include "safetrack/core/safety_decision.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "safetrack/core/pose2d.hpp"

namespace safetrack {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

double total_margin(const SafetyDecisionParams& p) {
  return p.intrusion_distance_m + p.sensing_uncertainty_m + p.robot_uncertainty_m;
}

double total_reaction_time(const SafetyDecisionParams& p) {
  return p.detection_time_s + p.reaction_time_s + p.robot_reaction_time_s;
}

// Ordering of commands by how much motion they allow: STOP < SLOW(s) < RUN.
double permissiveness(SafetyCommand command, double scale) {
  switch (command) {
    case SafetyCommand::kProtectiveStop:
      return -1.0;
    case SafetyCommand::kSlow:
      return scale;
    case SafetyCommand::kRun:
      break;
  }
  return 2.0;
}

bool finite_pose(const PlannedPose& p) {
  return std::isfinite(p.t_s) && std::isfinite(p.pose.x_m) && std::isfinite(p.pose.y_m) &&
         std::isfinite(p.pose.yaw_rad);
}

Pose2D interpolate(const PlannedPose& a, const PlannedPose& b, double t_s) {
  const double u = std::clamp((t_s - a.t_s) / (b.t_s - a.t_s), 0.0, 1.0);
  return {a.pose.x_m + u * (b.pose.x_m - a.pose.x_m), a.pose.y_m + u * (b.pose.y_m - a.pose.y_m),
          wrap_angle(a.pose.yaw_rad + u * wrap_angle(b.pose.yaw_rad - a.pose.yaw_rad))};
}

// Pose after t_s of a constant body twist, from the identity (exact arc).
Pose2D integrate_twist(const Twist2D& v, double t_s) {
  const double yaw = v.wz_radps * t_s;
  if (std::abs(yaw) < 1e-9) return {v.vx_mps * t_s, v.vy_mps * t_s, yaw};
  const double s = std::sin(yaw) / v.wz_radps;
  const double c = (1.0 - std::cos(yaw)) / v.wz_radps;
  return {s * v.vx_mps - c * v.vy_mps, c * v.vx_mps + s * v.vy_mps, wrap_angle(yaw)};
}

// fastest = max(fastest, v), a NaN speed (an overflowing joint velocity) as infinitely fast:
// std::max would keep the first argument and so the slower speed.
void keep_faster(double& fastest, double v) {
  fastest = std::isnan(v) ? kInf : std::max(fastest, v);
}

double point_segment_distance(const Eigen::Vector2d& p, const Eigen::Vector2d& a,
                              const Eigen::Vector2d& b) {
  const Eigen::Vector2d ab = b - a;
  const double len2 = ab.squaredNorm();
  const double u = len2 > 0.0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return (p - (a + u * ab)).norm();
}

}  // namespace

std::string_view fail_safe_cause_name(std::uint32_t cause_bit) {
  switch (cause_bit) {
    case kCauseRequiredSensorStale:
      return "required_sensor_stale";
    case kCauseRequiredSensorFaulted:
      return "required_sensor_faulted";
    case kCauseOdometryStale:
      return "odometry_stale";
    case kCauseJointStateStale:
      return "joint_state_stale";
    case kCauseFusionOverrun:
      return "fusion_overrun";
    case kCauseMissingPlan:
      return "missing_plan";
    case kCauseInvalidCalibration:
      return "invalid_calibration";
    case kCauseStartup:
      return "startup";
    case kCauseLatencyExceeded:
      return "latency_exceeded";
    case kCauseCapacityOverflow:
      return "capacity_overflow";
    case kCauseNonFinite:
      return "non_finite";
    case kCauseInputConflict:
      return "input_conflict";
    case kCauseRequiredSensorBlind:
      return "required_sensor_blind";
    default:
      return "unknown";
  }
}

std::string_view plan_status_name(PlanStatus status) {
  switch (status) {
    case PlanStatus::kValid:
      return "valid";
    case PlanStatus::kAbsent:
      return "absent";
    case PlanStatus::kEmpty:
      return "empty";
    case PlanStatus::kTooManyPoses:
      return "too_many_poses";
    case PlanStatus::kNotFinite:
      return "not_finite";
    case PlanStatus::kTimesNotIncreasing:
      return "times_not_increasing";
    case PlanStatus::kJump:
      return "jump";
    case PlanStatus::kStartsAwayFromRobot:
      return "starts_away_from_robot";
    case PlanStatus::kEndsBeforeNow:
      return "ends_before_now";
    case PlanStatus::kJointsMalformed:
      return "joints_malformed";
  }
  return "unknown";
}

double iso13855_intrusion_distance_m(double detection_height_m) {
  // NaN lands on the floor's value, the largest.
  const double h_mm =
      std::isnan(detection_height_m) ? 0.0 : std::clamp(detection_height_m * 1000.0, 0.0, 1000.0);
  return std::max(850.0, 1200.0 - 0.4 * h_mm) / 1000.0;
}

double standard_intrusion_distance_m(std::span<const double> lidar_heights_m) {
  if (lidar_heights_m.empty()) return iso13855_intrusion_distance_m(0.0);
  double c = 0.0;
  for (const double h : lidar_heights_m) c = std::max(c, iso13855_intrusion_distance_m(h));
  return c;
}

double protective_separation_m(const SafetyDecisionParams& p, double robot_speed_mps,
                               double human_speed_mps) {
  const double tr = total_reaction_time(p);
  const double a = p.braking_decel_mps2;
  const double ts = robot_speed_mps / a;
  const double s_h = human_speed_mps * (tr + ts);
  const double s_r = robot_speed_mps * tr;
  const double s_s = robot_speed_mps * robot_speed_mps / (2.0 * a);
  return s_h + s_r + s_s + total_margin(p);
}

double max_robot_speed_mps(const SafetyDecisionParams& p, double separation_m,
                           double human_speed_mps) {
  const double tr = total_reaction_time(p);
  const double a = p.braking_decel_mps2;
  const double b = a * tr + human_speed_mps;
  const double disc = b * b + 2.0 * a * (separation_m - total_margin(p) - human_speed_mps * tr);
  if (!(disc >= 0.0)) return -1.0;  // NaN separations land here too
  return std::sqrt(disc) - b;
}

PlanStatus validate_plan(const SafetyDecisionParams& p, std::span<const PlannedPose> plan) {
  if (plan.empty()) return PlanStatus::kEmpty;
  if (plan.size() > static_cast<std::size_t>(p.max_plan_poses)) return PlanStatus::kTooManyPoses;
  for (const PlannedPose& pose : plan) {
    if (!finite_pose(pose)) return PlanStatus::kNotFinite;
  }
  for (std::size_t i = 1; i < plan.size(); ++i) {
    const double dt = plan[i].t_s - plan[i - 1].t_s;
    if (!(dt > 0.0)) return PlanStatus::kTimesNotIncreasing;
    const double dist = std::hypot(plan[i].pose.x_m - plan[i - 1].pose.x_m,
                                   plan[i].pose.y_m - plan[i - 1].pose.y_m);
    const double turn = std::abs(wrap_angle(plan[i].pose.yaw_rad - plan[i - 1].pose.yaw_rad));
    if (dist > p.plan_max_speed_mps * dt || turn > p.plan_max_yaw_rate_radps * dt) {
      return PlanStatus::kJump;
    }
  }
  if (plan.back().t_s < 0.0) return PlanStatus::kEndsBeforeNow;
  // Where the plan puts the robot now; a plan that starts later may move there at the bounds.
  Pose2D now;
  double allowed_m = p.plan_start_tolerance_m;
  double allowed_rad = p.plan_start_tolerance_rad;
  if (plan.front().t_s >= 0.0) {
    now = plan.front().pose;
    allowed_m += p.plan_max_speed_mps * plan.front().t_s;
    allowed_rad += p.plan_max_yaw_rate_radps * plan.front().t_s;
  } else {
    std::size_t i = 1;
    while (plan[i].t_s < 0.0) ++i;  // ends at or after now, so i stays in range
    now = interpolate(plan[i - 1], plan[i], 0.0);
  }
  if (std::hypot(now.x_m, now.y_m) > allowed_m || std::abs(wrap_angle(now.yaw_rad)) > allowed_rad) {
    return PlanStatus::kStartsAwayFromRobot;
  }
  return PlanStatus::kValid;
}

SafetyDecision::SafetyDecision(const SafetyDecisionParams& params,
                               const PredictionParams& prediction,
                               std::span<const Eigen::Vector2d> polygon, const ArmEnvelope* arm)
    : params_(params), full_view_params_(params), step_s_(prediction.step_s) {
  full_view_params_.intrusion_distance_m =
      std::min(params_.intrusion_distance_m, params_.depth_intrusion_distance_m);
  rectangle_ = polygon.size() < 3;
  if (!rectangle_) {
    polygon_.assign(polygon.begin(), polygon.end());
  } else {
    const RobotFootprintParams& f = params_.footprint;
    polygon_ = {{f.front_m, f.left_m},
                {-f.rear_m, f.left_m},
                {-f.rear_m, -f.right_m},
                {f.front_m, -f.right_m}};
  }
  for (const Eigen::Vector2d& v : polygon_) circumradius_m_ = std::max(circumradius_m_, v.norm());
  const auto steps =
      static_cast<std::size_t>(std::lround(prediction.horizon_s / prediction.step_s)) + 1;
  poses_.resize(steps);
  to_footprint_.resize(steps);
  origin_.resize(steps);
  sample_margin_.resize(steps);
  plan_segment_.resize(steps);
  plan_u_.resize(steps);
  arm_motion_.assign(steps, 0.0);
  assessments_.reserve(static_cast<std::size_t>(params_.max_obstacles));
  if (arm != nullptr && arm->disc_count() > 0) {
    arm_envelope_.emplace(*arm);
    const std::size_t joints = arm->joint_count();
    for (const robot::Joint& j : arm->model().joints()) {
      continuous_.push_back(j.type == robot::JointType::kContinuous);
    }
    arm_now_.assign(joints, 0.0);
    arm_q_.assign(joints, 0.0);
    arm_qdot_.assign(joints, 0.0);
    last_q_.assign(joints, 0.0);
    measured_qdot_.assign(joints, 0.0);
    arm_discs_.resize(steps * arm->disc_count());
    arm_row_.resize(arm->disc_count());
    arm_prev_row_.resize(arm->disc_count());
    arm_kept_.assign(steps, 0);
  }
}

void SafetyDecision::reset() {
  have_output_ = false;
  pending_ = false;
}

void SafetyDecision::sweep(const SafetyInput& input, bool use_plan) {
  std::size_t segment = 0;  // plan[segment] is the last pose at or before t
  for (std::size_t k = 0; k < poses_.size(); ++k) {
    const double t = static_cast<double>(k) * step_s_;
    if (!use_plan) {
      poses_[k] = integrate_twist(input.velocity, t);
      continue;
    }
    const std::span<const PlannedPose> plan = input.plan;
    if (t <= plan.front().t_s) {
      // Before the plan starts: from the robot (identity) towards the first pose.
      const PlannedPose here{0.0, Pose2D{}};
      poses_[k] = plan.front().t_s > 0.0 ? interpolate(here, plan.front(), t) : plan.front().pose;
      plan_segment_[k] = -1;
      plan_u_[k] = plan.front().t_s > 0.0 ? std::clamp(t / plan.front().t_s, 0.0, 1.0) : 1.0;
      continue;
    }
    while (segment + 1 < plan.size() && plan[segment + 1].t_s <= t) ++segment;
    plan_segment_[k] = static_cast<std::ptrdiff_t>(segment);
    plan_u_[k] =
        segment + 1 < plan.size()
            ? std::clamp((t - plan[segment].t_s) / (plan[segment + 1].t_s - plan[segment].t_s), 0.0,
                         1.0)
            : 0.0;
    poses_[k] = segment + 1 < plan.size() ? interpolate(plan[segment], plan[segment + 1], t)
                                          : plan.back().pose;  // held at its end
  }
  sweep_arm(input, use_plan);
  for (std::size_t k = 0; k < poses_.size(); ++k) {
    to_footprint_[k] = Eigen::Rotation2Dd(poses_[k].yaw_rad).inverse().toRotationMatrix();
    origin_[k] = Eigen::Vector2d(poses_[k].x_m, poses_[k].y_m);
  }
  // Half the largest motion of any footprint point between two neighbouring samples.
  for (std::size_t k = 0; k < poses_.size(); ++k) {
    double motion = 0.0;
    for (std::size_t j : {k, k + 1}) {
      if (j == 0 || j >= poses_.size()) continue;
      const Pose2D& a = poses_[j - 1];
      const Pose2D& b = poses_[j];
      motion = std::max(motion, std::hypot(b.x_m - a.x_m, b.y_m - a.y_m) +
                                    reach_m_ * std::abs(wrap_angle(b.yaw_rad - a.yaw_rad)) +
                                    arm_motion_[j]);
    }
    sample_margin_[k] = k == 0 ? 0.0 : 0.5 * motion;
  }
}

double SafetyDecision::distance_to_footprint(std::size_t k, const Eigen::Vector2d& point) const {
  // Into the footprint's frame at pose k.
  const Eigen::Vector2d q = to_footprint_[k] * (point - origin_[k]);
  double d = 0.0;
  if (rectangle_) {
    const RobotFootprintParams& f = params_.footprint;
    const double dx = std::max({-f.rear_m - q.x(), 0.0, q.x() - f.front_m});
    const double dy = std::max({-f.right_m - q.y(), 0.0, q.y() - f.left_m});
    d = std::hypot(dx, dy);
  } else {
    bool inside = false;
    d = polygon_boundary_distance(q, inside);
    if (inside) return 0.0;
  }
  for (const RobotDisc& disc : arm_at(k)) {
    // The root only for a disc that can come nearer (a NaN point goes on and stays NaN).
    const double nearer = d + disc.radius_m;
    const Eigen::Vector2d offset = q - disc.centre;
    if (offset.squaredNorm() >= nearer * nearer) continue;
    d = std::min(d, std::max(0.0, offset.norm() - disc.radius_m));
  }
  return d;
}

double SafetyDecision::joint_delta(std::size_t j, double a, double b) const {
  return continuous_[j] ? wrap_angle(b - a) : b - a;
}

std::span<const RobotDisc> SafetyDecision::arm_at(std::size_t k) const {
  if (!arm_envelope_) return {};
  const std::size_t row = arm_stride_ > 0 ? k : 0;
  return {arm_discs_.data() + row * arm_stride_, arm_kept_[row]};
}

bool SafetyDecision::inside_footprint(const RobotDisc& d) const {
  const Eigen::Vector2d& c = d.centre;
  const double r = d.radius_m;
  if (rectangle_) {
    const RobotFootprintParams& f = params_.footprint;
    return c.x() - r >= -f.rear_m && c.x() + r <= f.front_m && c.y() - r >= -f.right_m &&
           c.y() + r <= f.left_m;
  }
  bool inside = false;
  return polygon_boundary_distance(c, inside) >= r && inside;
}

double SafetyDecision::polygon_boundary_distance(const Eigen::Vector2d& q, bool& inside) const {
  inside = false;
  double d = kInf;
  const std::size_t n = polygon_.size();
  for (std::size_t i = 0, j = n - 1; i < n; j = i++) {
    const Eigen::Vector2d& a = polygon_[i];
    const Eigen::Vector2d& b = polygon_[j];
    if ((a.y() > q.y()) != (b.y() > q.y()) &&
        q.x() < (b.x() - a.x()) * (q.y() - a.y()) / (b.y() - a.y()) + a.x()) {
      inside = !inside;
    }
    d = std::min(d, point_segment_distance(q, a, b));
  }
  return d;
}

bool SafetyDecision::plan_joints_fit(const SafetyInput& input) const {
  if (!arm_envelope_ || input.plan_joints.empty()) return true;  // nothing the arm would use
  const std::size_t joints = arm_now_.size();
  if (input.plan_joint_positions.size() != input.plan.size() * input.plan_joints.size()) {
    return false;
  }
  for (std::size_t m = 0; m < input.plan_joints.size(); ++m) {
    if (input.plan_joints[m] >= joints) return false;
    for (std::size_t n = 0; n < m; ++n) {
      if (input.plan_joints[n] == input.plan_joints[m]) return false;
    }
  }
  return std::all_of(input.plan_joint_positions.begin(), input.plan_joint_positions.end(),
                     [](double q) { return std::isfinite(q); });
}

std::uint32_t SafetyDecision::update_arm(const SafetyInput& input) {
  if (!arm_envelope_) return 0U;
  const std::span<const double> q = input.arm_positions;
  const bool usable = q.size() == arm_now_.size() &&
                      std::all_of(q.begin(), q.end(), [](double v) { return std::isfinite(v); });
  if (!usable) {
    // Nothing known of where the arm is: the home pose for the geometry, and fail safe.
    std::fill(arm_now_.begin(), arm_now_.end(), 0.0);
    last_arm_stamp_ns_ = 0;
    measured_known_ = false;
    return kCauseJointStateStale;
  }
  std::copy(q.begin(), q.end(), arm_now_.begin());
  if (input.arm_stamp_ns == 0) {
    // A fixed pose nobody measures (no joint-state input): it does not move.
    last_arm_stamp_ns_ = 0;
    std::fill(measured_qdot_.begin(), measured_qdot_.end(), 0.0);
    measured_known_ = true;
    return 0U;
  }
  if (last_arm_stamp_ns_ != 0 && input.arm_stamp_ns > last_arm_stamp_ns_) {
    const double dt = 1e-9 * static_cast<double>(input.arm_stamp_ns - last_arm_stamp_ns_);
    for (std::size_t j = 0; j < q.size(); ++j) {
      measured_qdot_[j] = joint_delta(j, last_q_[j], q[j]) / dt;
    }
    measured_known_ = true;
  } else if (input.arm_stamp_ns != last_arm_stamp_ns_) {
    measured_known_ = false;  // the first sample, or a stamp that went back: speed unknown
  }
  if (input.arm_stamp_ns != last_arm_stamp_ns_) {
    std::copy(q.begin(), q.end(), last_q_.begin());
    last_arm_stamp_ns_ = input.arm_stamp_ns;
  }
  return measured_known_ ? 0U : kCauseJointStateStale;
}

void SafetyDecision::sweep_arm(const SafetyInput& input, bool use_plan) {
  reach_m_ = circumradius_m_;
  planned_arm_speed_ = 0.0;
  arm_non_finite_ = false;
  std::fill(arm_motion_.begin(), arm_motion_.end(), 0.0);
  if (!arm_envelope_) return;
  ArmEnvelope& envelope = *arm_envelope_;
  const std::size_t discs = envelope.disc_count();
  const std::span<const std::uint16_t> joints = input.plan_joints;
  const bool along_plan = use_plan && !joints.empty();
  arm_stride_ = along_plan ? discs : 0;
  const std::size_t rows = along_plan ? poses_.size() : 1;
  const std::span<const PlannedPose> plan = input.plan;
  const auto row = [&](std::size_t i) {
    return input.plan_joint_positions.subspan(i * joints.size(), joints.size());
  };
  for (std::size_t k = 0; k < rows; ++k) {
    std::copy(arm_now_.begin(), arm_now_.end(), arm_q_.begin());
    if (along_plan) {
      // The same interpolation as the base pose at t_k (sweep()).
      const std::ptrdiff_t seg = plan_segment_[k];
      const double u = plan_u_[k];
      for (std::size_t m = 0; m < joints.size(); ++m) {
        const std::size_t j = joints[m];
        double a = arm_now_[j];
        double b = row(0)[m];
        if (seg >= 0) {
          const auto i = static_cast<std::size_t>(seg);
          a = row(i)[m];
          b = i + 1 < plan.size() ? row(i + 1)[m] : a;
        }
        arm_q_[j] = a + u * joint_delta(j, a, b);
      }
    }
    (void)envelope.compute(arm_q_, arm_row_);  // sizes fixed in the constructor: cannot fail
    for (const RobotDisc& d : arm_row_) {
      reach_m_ = std::max(reach_m_, d.centre.norm() + d.radius_m);
      if (!d.centre.allFinite() || !std::isfinite(d.radius_m)) arm_non_finite_ = true;
    }
    if (k > 0) {
      double& motion = arm_motion_[k];
      for (std::size_t i = 0; i < discs; ++i) {
        motion = std::max(motion, (arm_row_[i].centre - arm_prev_row_[i].centre).norm() +
                                      std::abs(arm_row_[i].radius_m - arm_prev_row_[i].radius_m));
      }
    }
    // A disc inside the footprint is never nearer to a point than the footprint is: only the
    // others are kept for the distances (most of an arm folded over its platform).
    std::size_t kept = 0;
    for (const RobotDisc& d : arm_row_) {
      if (!inside_footprint(d)) arm_discs_[k * discs + kept++] = d;
    }
    arm_kept_[k] = kept;
    std::swap(arm_row_, arm_prev_row_);
  }
  if (along_plan) planned_arm_speed_ = planned_arm_speed(input);
}

double SafetyDecision::planned_arm_speed(const SafetyInput& input) {
  ArmEnvelope& envelope = *arm_envelope_;
  const std::span<const std::uint16_t> joints = input.plan_joints;
  const std::span<const PlannedPose> plan = input.plan;
  // Positions at plan pose i (-1: now), the joints the plan does not name held.
  const auto at = [&](std::ptrdiff_t i, std::span<double> q) {
    std::copy(arm_now_.begin(), arm_now_.end(), q.begin());
    if (i < 0) return;
    const std::size_t first = static_cast<std::size_t>(i) * joints.size();
    for (std::size_t m = 0; m < joints.size(); ++m) {
      q[joints[m]] = input.plan_joint_positions[first + m];
    }
  };
  // Every segment the arm moves along before a stop takes effect: from now (or the segment
  // that contains now) to T_r, each judged at both of its ends (the lever arms change on it).
  const double until_s = total_reaction_time(params_);
  double fastest = 0.0;
  for (std::ptrdiff_t i = -1; i + 1 < static_cast<std::ptrdiff_t>(plan.size()); ++i) {
    const double start_s = i < 0 ? 0.0 : plan[static_cast<std::size_t>(i)].t_s;
    const double end_s = plan[static_cast<std::size_t>(i + 1)].t_s;
    if (end_s <= 0.0) continue;
    if (start_s > until_s) break;
    at(i, arm_q_);
    at(i + 1, arm_qdot_);
    const double dt = end_s - start_s;
    for (std::size_t j = 0; j < arm_qdot_.size(); ++j) {
      arm_qdot_[j] = joint_delta(j, arm_q_[j], arm_qdot_[j]) / dt;
    }
    keep_faster(fastest, envelope.point_speed_bound(arm_q_, arm_qdot_));
    at(i + 1, arm_q_);
    keep_faster(fastest, envelope.point_speed_bound(arm_q_, arm_qdot_));
  }
  return fastest;
}

ObstacleAssessment SafetyDecision::contact(double robot_speed, bool non_finite) const {
  ObstacleAssessment a;
  a.non_finite = non_finite;
  a.current_distance_m = a.min_distance_m = a.equivalent_separation_m = 0.0;
  a.time_to_collision_s = 0.0;
  a.human_speed_mps = params_.human_speed_floor_mps;
  decide_command(a, robot_speed);
  return a;
}

ObstacleAssessment SafetyDecision::assess(const PredictedTrack& track, double robot_speed) const {
  const bool finite = track.finite && track.tracked_velocity.allFinite() &&
                      track.velocity.allFinite() && std::isfinite(track.velocity_sigma_mps) &&
                      std::isfinite(track.shape_extent_m) &&
                      std::all_of(track.steps.begin(), track.steps.end(),
                                  [](const PredictedStep& s) {
                                    return s.position.allFinite() && std::isfinite(s.radius_m);
                                  }) &&
                      std::all_of(track.shape_offsets.begin(), track.shape_offsets.end(),
                                  [](const Eigen::Vector2d& o) { return o.allFinite(); });
  if (!finite || track.steps.empty()) {
    // Nothing known of where it is: never silently ignored, decided as in contact.
    ObstacleAssessment a = contact(robot_speed, !finite);
    a.track_id = track.track_id;
    return a;
  }
  ObstacleAssessment a;
  a.track_id = track.track_id;
  a.moving = track.moving && !params_.assume_stationary;
  // An upper confidence bound of the tracked speed, whether or not the tracker calls it moving.
  const double speed_ucb =
      track.tracked_velocity.norm() +
      params_.speed_confidence_sigmas * std::max(0.0, track.velocity_sigma_mps);
  a.human_speed_mps = params_.assume_stationary
                          ? params_.human_speed_floor_mps
                          : std::max({params_.human_speed_floor_mps, speed_ucb,
                                      a.moving ? track.velocity.norm() : 0.0});
  const double closing = robot_speed + a.human_speed_mps;
  const double obstacle_margin = a.moving ? 0.5 * track.velocity.norm() * step_s_ : 0.0;
  const std::size_t steps = std::min(poses_.size(), track.steps.size());
  a.min_distance_m = kInf;
  a.equivalent_separation_m = kInf;
  a.current_distance_m = kInf;
  for (std::size_t k = 0; k < steps; ++k) {
    // Held in place under assume_stationary: the shape of now, at every step.
    const PredictedStep& s = a.moving ? track.steps[k] : track.steps[0];
    const double t = static_cast<double>(k) * step_s_;
    const double margin = k == 0 ? 0.0 : sample_margin_[k] + obstacle_margin;
    // Cheap lower bound from the centres; skip the cells when this step cannot matter.
    const double centre = (s.position - origin_[k]).norm();
    const double lower = centre - track.shape_extent_m - s.radius_m - reach_m_ - margin;
    if (k > 0 && lower > 0.0 && lower >= a.min_distance_m &&
        lower + closing * t >= a.equivalent_separation_m) {
      continue;
    }
    double cells = kInf;
    for (const Eigen::Vector2d& offset : track.shape_offsets) {
      cells = std::min(cells, distance_to_footprint(k, s.position + offset));
    }
    const double d = std::max(0.0, cells - s.radius_m - margin);
    if (k == 0) a.current_distance_m = d;
    a.min_distance_m = std::min(a.min_distance_m, d);
    a.equivalent_separation_m = std::min(a.equivalent_separation_m, d + closing * t);
    if (d <= 0.0 && !std::isfinite(a.time_to_collision_s)) a.time_to_collision_s = t;
  }
  // Seen with its arms by a depth camera: only the reach it cannot resolve remains.
  const bool full_view = (track.sensor_mask & depth_sensor_mask_) != 0 &&
                         track.max_z_m - track.min_z_m >= params_.depth_full_view_height_m;
  decide_command(a, robot_speed, full_view);
  return a;
}

ObstacleAssessment SafetyDecision::assess_occupancy(const OccupiedCellDiscs& cells,
                                                    double robot_speed) const {
  ObstacleAssessment a;
  a.occupancy = true;
  a.human_speed_mps = params_.human_speed_floor_mps;
  a.current_distance_m = a.min_distance_m = kInf;
  const double closing = robot_speed + a.human_speed_mps;
  // d_eq at or beyond S_p at the reference speed is RUN whatever its value: the cut-off.
  const double reference = std::max(robot_speed, params_.reference_speed_mps);
  const double cutoff = protective_separation_m(params_, reference, a.human_speed_mps);
  double best = std::isfinite(cutoff) ? cutoff : kInf;
  // Every sweep pose lies within `sweep_radius` of the robot's origin, footprint and margin
  // included: a cell farther than that plus the cut-off never matters.
  double sweep_radius = 0.0;
  for (std::size_t k = 0; k < poses_.size(); ++k) {
    sweep_radius = std::max(sweep_radius, origin_[k].norm() + sample_margin_[k]);
  }
  sweep_radius += reach_m_ + std::max(0.0, cells.radius_m);
  for (const Eigen::Vector2d& c : cells.centres) {
    if (!c.allFinite()) return contact(robot_speed, true);
    if (c.norm() - sweep_radius >= best) continue;
    for (std::size_t k = 0; k < poses_.size(); ++k) {
      const double t = static_cast<double>(k) * step_s_;
      const double margin = sample_margin_[k] + cells.radius_m;
      // Cheap lower bound from the step's origin before the exact distance.
      if (k > 0 && (c - origin_[k]).norm() - reach_m_ - margin + closing * t >= best) continue;
      const double d = std::max(0.0, distance_to_footprint(k, c) - margin);
      if (k == 0) a.current_distance_m = std::min(a.current_distance_m, d);
      a.min_distance_m = std::min(a.min_distance_m, d);
      if (d <= 0.0) a.time_to_collision_s = std::min(a.time_to_collision_s, t);
      best = std::min(best, d + closing * t);
    }
  }
  a.equivalent_separation_m = best;
  decide_command(a, robot_speed);
  return a;
}

void SafetyDecision::decide_command(ObstacleAssessment& a, double robot_speed,
                                    bool full_view) const {
  const SafetyDecisionParams& p = full_view ? full_view_params_ : params_;
  a.intrusion_distance_m = p.intrusion_distance_m;
  a.required_separation_m = protective_separation_m(p, robot_speed, a.human_speed_mps);
  // The scale's reference: the current speed, or the configured one if higher, so that the
  // controller applying it to its commanded speed stays below `allowed` after slowing down. RUN
  // lets the robot reach the reference speed, so RUN needs S_p at that speed.
  const double reference = std::max(robot_speed, p.reference_speed_mps);
  const double run_separation = reference > robot_speed
                                    ? protective_separation_m(p, reference, a.human_speed_mps)
                                    : a.required_separation_m;
  if (a.equivalent_separation_m >= run_separation) {
    a.command = SafetyCommand::kRun;
    a.speed_scale = 1.0;
    return;
  }
  const double allowed = max_robot_speed_mps(p, a.equivalent_separation_m, a.human_speed_mps);
  const double scale = reference > 0.0 ? std::clamp(allowed / reference, 0.0, 1.0) : 0.0;
  if (scale >= p.min_speed_scale && scale > 0.0) {
    a.command = SafetyCommand::kSlow;
    a.speed_scale = scale;
  } else {
    a.command = SafetyCommand::kProtectiveStop;
    a.speed_scale = 0.0;
  }
}

SafetyDecision::Decided SafetyDecision::apply_hysteresis(const Decided& candidate,
                                                         MonoTimeNs stamp_ns) {
  const auto more_restrictive = [](const Decided& x, const Decided& y) {
    return permissiveness(x.command, x.scale) < permissiveness(y.command, y.scale) ? x : y;
  };
  if (!have_output_) {
    have_output_ = true;
    current_ = candidate;
    pending_ = false;
    return current_;
  }
  if (permissiveness(candidate.command, candidate.scale) <=
      permissiveness(current_.command, current_.scale)) {
    current_ = candidate;  // escalation (or the same): at once
    pending_ = false;
    return current_;
  }
  if (!pending_ || stamp_ns < pending_since_ns_) {  // a stamp going back restarts the hold
    pending_ = true;
    pending_since_ns_ = stamp_ns;
    pending_worst_ = candidate;
  } else {
    pending_worst_ = more_restrictive(pending_worst_, candidate);
  }
  const auto hold_ns = static_cast<MonoTimeNs>(std::llround(params_.release_hold_s * 1e9));
  if (stamp_ns - pending_since_ns_ >= hold_ns) {
    current_ = pending_worst_;
    pending_ = false;
    if (permissiveness(candidate.command, candidate.scale) >
        permissiveness(current_.command, current_.scale)) {
      pending_ = true;  // still wants to go further: the next hold starts now
      pending_since_ns_ = stamp_ns;
      pending_worst_ = candidate;
    }
  }
  return current_;
}

const SafetyOutput& SafetyDecision::decide(const SafetyInput& input) {
  SafetyOutput& out = output_;
  out = SafetyOutput{};
  assessments_.clear();

  // Non-finite values on the robot's side: each is a contact (below) and the cause kNonFinite.
  // (Unusable arm positions are the arm's own cause, see update_arm.)
  bool robot_non_finite = false;
  depth_sensor_mask_ = input.depth_sensor_mask;

  out.plan_status = input.plan_available ? validate_plan(params_, input.plan) : PlanStatus::kAbsent;
  if (out.plan_status == PlanStatus::kValid && !plan_joints_fit(input)) {
    out.plan_status = PlanStatus::kJointsMalformed;
  }
  out.velocity_held = out.plan_status != PlanStatus::kValid;
  out.fail_safe_causes = input.fail_safe_causes | update_arm(input);
  if (out.velocity_held && params_.plan_required) out.fail_safe_causes |= kCauseMissingPlan;
  if (out.plan_status == PlanStatus::kNotFinite) robot_non_finite = true;

  Twist2D velocity = input.velocity;
  const bool velocity_finite = std::isfinite(velocity.vx_mps) && std::isfinite(velocity.vy_mps) &&
                               std::isfinite(velocity.wz_radps);
  if (!velocity_finite) {
    // Nothing to sweep with: stand still for the geometry, and fail safe as for stale odometry.
    velocity = Twist2D{};
    out.fail_safe_causes |= kCauseOdometryStale;
    robot_non_finite = true;
  }
  SafetyInput swept = input;
  swept.velocity = velocity;
  sweep(swept, !out.velocity_held);
  if (arm_non_finite_) robot_non_finite = true;  // a disc of the arm's sweep is not finite
  // The arm's fastest point, measured or planned: whichever moves faster (an arm off its plan
  // is caught by the measurement, an arm about to accelerate by the plan).
  out.arm_speed_mps = planned_arm_speed_;
  if (arm_envelope_ && measured_known_) {
    keep_faster(out.arm_speed_mps, arm_envelope_->point_speed_bound(arm_now_, measured_qdot_));
  }
  out.robot_speed_mps = std::hypot(velocity.vx_mps, velocity.vy_mps) +
                        std::abs(velocity.wz_radps) * reach_m_ + out.arm_speed_mps;

  Decided decided;
  const auto consider = [&](const ObstacleAssessment& a) {
    if (!a.moving) {
      out.min_stationary_distance_m = std::min(out.min_stationary_distance_m, a.current_distance_m);
      out.min_stationary_swept_distance_m =
          std::min(out.min_stationary_swept_distance_m, a.min_distance_m);
    }
    const bool worse =
        permissiveness(a.command, a.speed_scale) < permissiveness(decided.command, decided.scale) ||
        (out.has_reason && a.command == out.reason.command &&
         a.speed_scale == out.reason.speed_scale &&
         a.equivalent_separation_m < out.reason.equivalent_separation_m);
    if (worse && a.command != SafetyCommand::kRun) {
      decided = {a.command, a.speed_scale};
      out.reason = a;
      out.has_reason = true;
    }
    if (assessments_.size() < assessments_.capacity()) {
      assessments_.push_back(a);
    } else {
      ++out.obstacles_not_reported;
    }
  };
  bool non_finite = false;
  const auto consider_checked = [&](const ObstacleAssessment& a) {
    non_finite = non_finite || a.non_finite;
    consider(a);
  };
  if (robot_non_finite) consider_checked(contact(out.robot_speed_mps, true));
  for (const PredictedTrack& track : input.tracks) {
    consider_checked(assess(track, out.robot_speed_mps));
  }
  if (!input.occupied.centres.empty()) {
    consider_checked(assess_occupancy(input.occupied, out.robot_speed_mps));
  }
  const CloseRangeInput& close = input.close_range;
  if (close.available && !(std::isnan(close.min_distance_m) || close.min_distance_m == -kInf)) {
    ObstacleAssessment a;
    a.close_range = true;
    const double d = std::max(0.0, close.min_distance_m);
    a.current_distance_m = a.min_distance_m = a.equivalent_separation_m = d;
    a.time_to_collision_s = d <= 0.0 ? 0.0 : kInf;
    a.human_speed_mps = params_.human_speed_floor_mps;
    decide_command(a, out.robot_speed_mps);
    consider_checked(a);
  } else if (close.available) {
    ObstacleAssessment a = contact(out.robot_speed_mps, true);
    a.close_range = true;
    consider_checked(a);
  }
  if (non_finite) out.fail_safe_causes |= kCauseNonFinite;
  out.decided_command = decided.command;
  out.decided_speed_scale = decided.scale;

  Decided candidate = decided;
  out.fail_safe_active = out.fail_safe_causes != 0;
  if (out.fail_safe_active) {
    Decided safe{params_.fail_safe_command, 1.0};
    if (safe.command == SafetyCommand::kSlow) safe.scale = params_.fail_safe_speed_scale;
    if (safe.command == SafetyCommand::kProtectiveStop) safe.scale = 0.0;
    if (permissiveness(safe.command, safe.scale) <
        permissiveness(candidate.command, candidate.scale)) {
      candidate = safe;
    }
  }
  const Decided result = apply_hysteresis(candidate, input.stamp_ns);
  out.command = result.command;
  out.speed_scale = result.scale;
  out.release_pending = pending_;
  out.obstacles = assessments_;
  return out;
}

}  // namespace safetrack
