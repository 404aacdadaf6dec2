#pragma once
// The safety decision: from predicted tracks (prediction.hpp), the robot's plan and velocity and
// the caller's fail-safe causes, one command per cycle for the robot's safety controller: RUN,
// SLOW with a speed scale, or PROTECTIVE_STOP, with its reason.
//
// Speed and separation monitoring, ISO/TS 15066 5.5.4 (the terms as docs/SAFETY.md and docs/CAN.md
// use them):
//   S_p(v_r) = S_h + S_r + S_s + C + Z_d + Z_r
//     S_h = v_h (T_r + T_s),  S_r = v_r T_r,  S_s = v_r^2 / (2 a),  T_s = v_r / a
//   the constant-deceleration variant: T_r = detection_time_s (an obstacle that enters just after
//   a lidar's beam passed its bearing is measured one scan period later: the longest sensor
//   period) + reaction_time_s (safetrack's worst-case latency from a measurement to the stop
//   command) + robot_reaction_time_s (controller, until braking starts), a =
//   braking_decel_mps2; C = intrusion_distance_m, Z_d = sensing_uncertainty_m, Z_r =
//   robot_uncertainty_m, C_tot = C + Z_d + Z_r. Solved for the largest robot speed at separation d:
//   v_r,max(d) = sqrt((a T_r + v_h)^2 + 2 a (d - C_tot - v_h T_r)) - (a T_r + v_h)  (< 0: none).
//   v_h = max(human_speed_floor_mps, |v| + speed_confidence_sigmas * sigma_v) for every track,
//   moving or not: |v| its tracked speed, sigma_v the square root of the largest eigenvalue of its
//   velocity covariance (an upper confidence bound of its speed: a vehicle at 3 m/s is not held at
//   the floor until it has been classified moving; a new track's unconverged prior, 1.5 m/s sigma,
//   raises it too). The floor alone (a standing object may be a person about to walk) for the
//   close-range distance, the raw occupied cells, and every obstacle under assume_stationary.
//   v_r = |(vx, vy)| + |yaw rate| * R + v_arm: a bound of the speed of
//   the robot's fastest point. R is the reach of footprint and arm (the farthest point of either
//   from the base origin over the sweep); v_arm bounds the speed of the arm's fastest point
//   relative to the base (ArmEnvelope::point_speed_bound: joint velocities through forward
//   kinematics), the larger of the arm's speed measured now (joint velocities: the difference of
//   the last two joint-state samples over their stamps) and its planned speed (the plan's joint
//   velocities on every segment from now to T_r, each judged at both ends: what the arm does
//   before a stop can take effect). A non-finite arm speed is taken as infinite.
//
// Separation. The robot footprint is swept along the plan, sampled at the prediction's step
// times t_k (k = 0 is now). D(t_k) is the distance between the robot at its planned pose and
// the obstacle's predicted, enlarged shape (cell discs) at t_k, less a sampling margin for k > 0
// (half the largest relative motion between two samples, base and arm, so a contact between
// samples is not missed). The robot is the footprint plus, with an ArmEnvelope, the arm's discs
// in the footprint frame of that step, computed at the plan's joint positions interpolated at
// t_k (joints the plan does not name, and every joint without a valid plan or without joints in
// it: held at the current positions); discs inside the footprint are left out, they never come
// nearer than it. The separation that enters the formula is the equivalent current separation
//   d_eq = min_k ( D(t_k) + (v_r + v_h) t_k )
// i.e. the current separation that, closing at ISO's worst-case speed v_r + v_h, would shrink to
// the predicted D(t_k) at t_k. k = 0 gives the plain ISO current separation, so the prediction can
// only make the decision more restrictive than plain speed and separation monitoring, never less;
// it adds what closes faster than the worst case (a runner above the floor, a plan that
// accelerates or turns toward an obstacle, the growing uncertainty).
//   assume_stationary: obstacles held at their current position and enlargement (no prediction),
//   v_h = the floor: the classical comparison.
//
// Raw-occupancy backstop. Every occupied grid cell of the cycle (SafetyInput::occupied, the
// fusion grid's cells as discs) is an obstacle too, stationary at the floor speed, whether or
// not a track owns it: an object the clustering, tracking or prediction lost (overflow, a
// non-finite state, a track not yet born) still protects. Tracks only add to it (their velocity
// and prediction); they never remove a cell. All cells share v_h, so the most restrictive is the
// one of least d_eq, and they enter the decision as one obstacle (`occupancy`, the nearest
// cell). Bounded work, no allocation: a cell farther than the sweep's reach plus S_p at the
// reference speed cannot matter and is skipped after one distance to the robot's origin; the
// others are compared step by step with a cheap bound first, as the tracks are.
//
// Non-finite values fail closed. A track whose state or covariance is not finite (the predictor
// keeps it, PredictedTrack::finite false), a non-finite predicted position, radius, shape offset,
// tracked velocity or velocity sigma, a non-finite occupied cell or arm disc, a close-range
// distance given as NaN or -inf, a non-finite current velocity or plan: each is decided as an
// obstacle in contact (STOP at any fail_safe_command) and adds the cause kCauseNonFinite. The
// close-range input says explicitly whether there is a value (CloseRangeInput::available):
// "no camera / nothing computed" is not a NaN.
//
// Intrusion distance. C = intrusion_distance_m (ISO 13855 for the lidar planes: a person's arm
// reaches ahead of the legs a floor lidar sees). A track that a depth camera saw
// (SafetyInput::depth_sensor_mask) over at least depth_full_view_height_m of height is seen
// with its arms, so only the reach the camera cannot resolve remains: C = min(C,
// depth_intrusion_distance_m) for that track (ObstacleAssessment::intrusion_distance_m). Raw
// cells, the close-range distance and everything else keep C.
//
// Command per obstacle: d_eq >= S_p(v_r): scale 1. Otherwise the largest scale s with
// S_p(s v_r) <= d_eq, s = v_r,max(d_eq) / v_ref, v_ref = max(v_r, reference_speed_mps) (a robot
// already slowed keeps the scale relative to its top speed, not to its slowed speed; RUN then
// needs d_eq >= S_p(v_ref), the speed RUN lets it reach);
// s >= min_speed_scale: SLOW(s); else (also for a
// standing robot with d_eq < S_p(0)) PROTECTIVE_STOP. The cycle's command is the most restrictive
// over all obstacles, its reason the obstacle that set it.
//
// Plan. A plan is rejected (PlanStatus) when empty, longer than max_plan_poses, not finite, its
// times not strictly increasing, two consecutive poses farther apart than plan_max_speed_mps /
// plan_max_yaw_rate_radps allow, its pose at t = 0 farther from the robot than the start
// tolerance, when it ended before now, or (with an arm) when its joints do not fit the robot
// model (an index beyond the model or named twice, a row count that is not the plan's, a value
// not finite). An absent or rejected plan is never used: the robot is
// swept with its current velocity held, the output says so, and with plan_required the cause
// kMissingPlan is added. After its last pose the robot is held at that pose.
//
// Fail-safe. Any set cause (input bits, plus kMissingPlan above, plus kOdometryStale and
// kCauseNonFinite for a non-finite current velocity, then taken as zero, plus kCauseNonFinite
// above, plus kJointStateStale for arm positions that do not fit the model or are not finite,
// then taken as the home pose, or for an arm speed not known yet: one measured joint-state sample
// and no second one, or a stamp that went back) makes the command at least as restrictive as
// fail_safe_command; the output names the causes.
//
// Hysteresis, on the caller's stamps (no clocks here): a more restrictive command (or a lower
// scale) is output at once; a less restrictive one only after release_hold_s of stamps in which
// every command was less restrictive than the output, and then the most restrictive of those.
// A stamp that goes back restarts the hold.
//
// Pure and deterministic; allocates only in the constructor.
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <limits>
#include <optional>
#include <span>
#include <string_view>
#include <utility>
#include <vector>

#include "safetrack/core/arm_envelope.hpp"
#include "safetrack/core/fusion_grid.hpp"
#include "safetrack/core/param_archive.hpp"
#include "safetrack/core/prediction.hpp"
#include "safetrack/core/types.hpp"

namespace safetrack {

enum class SafetyCommand : std::uint8_t {
  kRun = 0,
  kSlow = 1,            ///< with a speed scale in [min_speed_scale, 1)
  kProtectiveStop = 2,  ///< scale 0
};

constexpr std::array<std::pair<SafetyCommand, std::string_view>, 3> enum_names(SafetyCommand) {
  return {{{SafetyCommand::kRun, "run"},
           {SafetyCommand::kSlow, "slow"},
           {SafetyCommand::kProtectiveStop, "protective_stop"}}};
}

/// Bits of the fail-safe cause mask. Unknown bits are causes too (named "unknown").
enum FailSafeCause : std::uint32_t {
  kCauseRequiredSensorStale = 1U << 0,
  kCauseRequiredSensorFaulted = 1U << 1,
  kCauseOdometryStale = 1U << 2,
  kCauseJointStateStale = 1U << 3,
  kCauseFusionOverrun = 1U << 4,
  kCauseMissingPlan = 1U << 5,  ///< also set by the decision for an absent or rejected plan
  kCauseInvalidCalibration = 1U << 6,
  kCauseStartup = 1U << 7,               ///< a required sensor or enabled input not seen yet
  kCauseLatencyExceeded = 1U << 8,       ///< data behind the decision older than reaction_time_s
  kCauseCapacityOverflow = 1U << 9,      ///< clusters/tracks/hypotheses/candidates overflowed
  kCauseNonFinite = 1U << 10,            ///< a non-finite value on the way to the decision
  kCauseInputConflict = 1U << 11,        ///< several writers of one of this robot's inputs
  kCauseRequiredSensorBlind = 1U << 12,  ///< a required sensor delivers too little to trust
};
inline constexpr std::uint32_t kKnownFailSafeCauses = (1U << 13) - 1U;

/// Name of one cause bit, e.g. "odometry_stale"; "unknown" for other bits.
std::string_view fail_safe_cause_name(std::uint32_t cause_bit);

enum class PlanStatus : std::uint8_t {
  kValid = 0,            ///< used
  kAbsent,               ///< no plan given
  kEmpty,                ///< given, without poses
  kTooManyPoses,         ///< more than max_plan_poses
  kNotFinite,            ///< a time or pose is NaN or infinite
  kTimesNotIncreasing,   ///< times not strictly increasing
  kJump,                 ///< two consecutive poses imply a speed or yaw rate beyond the bounds
  kStartsAwayFromRobot,  ///< its pose at t = 0 is not where the robot is
  kEndsBeforeNow,        ///< its last pose is in the past
  kJointsMalformed,      ///< its joints do not fit the arm's robot model
};
std::string_view plan_status_name(PlanStatus status);

struct RobotFootprintParams {
  double front_m{0.4};  ///< base origin to the front edge [m]
  double rear_m{0.4};   ///< base origin to the rear edge [m]
  double left_m{0.3};   ///< base origin to the left edge [m]
  double right_m{0.3};  ///< base origin to the right edge [m]

  template <typename Archive>
  void serialize(Archive& a) {
    a("front_m", front_m, Bounds{-10.0, 10.0}, "robot base origin to the footprint's front [m]");
    a("rear_m", rear_m, Bounds{-10.0, 10.0}, "robot base origin to the footprint's rear [m]");
    a("left_m", left_m, Bounds{-10.0, 10.0}, "robot base origin to the footprint's left [m]");
    a("right_m", right_m, Bounds{-10.0, 10.0}, "robot base origin to the footprint's right [m]");
  }
};

struct SafetyDecisionParams {
  double human_speed_floor_mps{1.6};   ///< v_h at least this (ISO/TS 15066 default) [m/s]
  double reaction_time_s{0.1};         ///< safetrack's worst-case latency, part of T_r [s]
  double robot_reaction_time_s{0.05};  ///< controller: stop command to braking, part of T_r [s]
  /// The sensors' detection delay, part of T_r: an obstacle entering just after a beam passed
  /// its bearing is measured one scan period later. Not a key: the daemon's configuration sets
  /// it to the longest period (1 / rate_hz) of its sensors (sensor_detection_time) [s].
  double detection_time_s{0.0};
  double braking_decel_mps2{1.0};  ///< guaranteed deceleration a of the robot [m/s^2]
  /// C [m]. ISO 13855 for a detection plane at the floor (its largest value): what applies when
  /// the detection height is unknown. The daemon's configuration replaces it, unless the key is
  /// set, by standard_intrusion_distance_m() of its lidars' mounting heights.
  double intrusion_distance_m{1.2};
  double sensing_uncertainty_m{0.05};  ///< Z_d [m]
  double robot_uncertainty_m{0.05};    ///< Z_r [m]
  double min_speed_scale{0.1};         ///< a lower scale becomes PROTECTIVE_STOP [1]
  double reference_speed_mps{0.0};     ///< SLOW scale = v_r,max / max(v_r, this) [m/s]
  double release_hold_s{0.5};          ///< a less restrictive command waits this long [s]
  SafetyCommand fail_safe_command{SafetyCommand::kProtectiveStop};
  double fail_safe_speed_scale{0.2};     ///< scale of a SLOW fail_safe_command [1]
  bool plan_required{true};              ///< absent or rejected plan: cause kMissingPlan
  bool assume_stationary{false};         ///< all obstacles stationary, no prediction (comparison)
  int max_plan_poses{512};               ///< longest plan accepted [1]
  double plan_max_speed_mps{3.0};        ///< fastest plausible motion between two poses [m/s]
  double plan_max_yaw_rate_radps{3.0};   ///< fastest plausible rotation between poses [rad/s]
  double plan_start_tolerance_m{0.3};    ///< plan at t = 0 at most this far from the robot [m]
  double plan_start_tolerance_rad{0.3};  ///< and turned at most this much [rad]
  int max_obstacles{256};                ///< assessments kept per cycle (all are decided on) [1]
  double speed_confidence_sigmas{1.5};   ///< v_h >= |v| + this many velocity sigmas [1]
  /// C of a track a depth camera sees over its full height: ISO 13855 C = 8 (d - 14) mm for a
  /// detection capability d = 40 mm (a hand), 0.208 m [m].
  double depth_intrusion_distance_m{0.21};
  double depth_full_view_height_m{1.2};  ///< height span of "its full height" [m]
  RobotFootprintParams footprint;        ///< rectangle, unless a polygon is given

  template <typename Archive>
  void serialize(Archive& a) {
    a("human_speed_floor_mps", human_speed_floor_mps, Bounds{0.0, 10.0},
      "human speed v_h is at least this; stationary obstacles move at it (ISO/TS 15066: 1.6) "
      "[m/s]");
    a("reaction_time_s", reaction_time_s, Bounds{0.0, 5.0},
      "safetrack's worst-case latency from a measurement to the stop command, part of T_r [s]");
    a("robot_reaction_time_s", robot_reaction_time_s, Bounds{0.0, 5.0},
      "safety controller's time from the stop command to the start of braking, part of T_r [s]");
    a("braking_decel_mps2", braking_decel_mps2, Bounds{0.0, 50.0, Bounds::kOpenMin},
      "deceleration the robot's brakes guarantee [m/s^2]");
    a("intrusion_distance_m", intrusion_distance_m, Bounds{0.0, 5.0},
      "intrusion distance C: how far a body part reaches beyond where it is detected. Unset: "
      "ISO 13855:2010 6.3 for the lowest lidar's mounting height H, C = 1.2 m - 0.4 H, at "
      "least 0.85 m (H clamped to 0..1 m; no lidar: 1.2 m); a smaller value is below the "
      "standard [m]");
    a("sensing_uncertainty_m", sensing_uncertainty_m, Bounds{0.0, 5.0},
      "position uncertainty of the sensing Z_d [m]");
    a("robot_uncertainty_m", robot_uncertainty_m, Bounds{0.0, 5.0},
      "position uncertainty of the robot Z_r [m]");
    a("min_speed_scale", min_speed_scale, Bounds{0.0, 1.0},
      "a speed scale below this is a protective stop instead [1]");
    a("reference_speed_mps", reference_speed_mps, Bounds{0.0, 20.0},
      "the SLOW scale is v_r,max / max(current speed, this): set it to the robot's top speed "
      "when the controller applies the scale to its commanded speed; 0 = relative to the "
      "current speed (docs/CAN.md) [m/s]");
    a("release_hold_s", release_hold_s, Bounds{0.0, 60.0},
      "a less restrictive command is output only after this long of less restrictive "
      "decisions [s]");
    a("fail_safe_command", fail_safe_command, kAny,
      "command forced by any fail-safe cause: run, slow or protective_stop");
    a("fail_safe_speed_scale", fail_safe_speed_scale, Bounds{0.0, 1.0},
      "speed scale when fail_safe_command is slow [1]");
    a("plan_required", plan_required, kAny,
      "an absent or rejected plan is the fail-safe cause missing_plan");
    a("assume_stationary", assume_stationary, kAny,
      "treat every obstacle as stationary, without prediction (for comparison)");
    a("max_plan_poses", max_plan_poses, Bounds{1, 100000}, "longest plan accepted [poses]");
    a("plan_max_speed_mps", plan_max_speed_mps, Bounds{0.0, 50.0, Bounds::kOpenMin},
      "two consecutive plan poses implying a faster motion reject the plan [m/s]");
    a("plan_max_yaw_rate_radps", plan_max_yaw_rate_radps, Bounds{0.0, 50.0, Bounds::kOpenMin},
      "two consecutive plan poses implying a faster rotation reject the plan [rad/s]");
    a("plan_start_tolerance_m", plan_start_tolerance_m, Bounds{0.0, 10.0},
      "the plan's pose at the cycle stamp may be this far from the robot [m]");
    a("plan_start_tolerance_rad", plan_start_tolerance_rad, Bounds{0.0, 3.2},
      "the plan's heading at the cycle stamp may differ this much from the robot's [rad]");
    a("max_obstacles", max_obstacles, Bounds{1, 65535},
      "per-obstacle assessments reported per cycle; all obstacles are decided on [1]");
    a("speed_confidence_sigmas", speed_confidence_sigmas, Bounds{0.0, 10.0},
      "every track's human speed v_h is at least its tracked speed plus this many standard "
      "deviations of its velocity (an upper confidence bound; 1.5: about 93 % one-sided), "
      "moving or not [1]");
    a("depth_intrusion_distance_m", depth_intrusion_distance_m, Bounds{0.0, 5.0},
      "intrusion distance C of a track a depth camera sees over depth_full_view_height_m of "
      "height (its arms are seen; ISO 13855 C = 8 (d - 14) mm at d = 40 mm); never above "
      "intrusion_distance_m [m]");
    a("depth_full_view_height_m", depth_full_view_height_m, Bounds{0.0, 10.0},
      "a track seen by a depth camera whose points span at least this height gets "
      "depth_intrusion_distance_m [m]");
    a.nested("footprint", footprint);
  }
};

/// One pose of the robot's plan: the base pose in the current base frame (the robot is at the
/// identity now) at t_s after the cycle stamp.
struct PlannedPose {
  double t_s{0.0};
  Pose2D pose;
};

/// The depth cameras' smallest 3D distance from the robot (arm included) to any obstacle at close
/// range, decided on like a stationary obstacle at that separation at the floor speed.
struct CloseRangeInput {
  bool available{false};  ///< false: no camera, or none computed a value this cycle (ignored)
  /// When available: the distance [m]; +inf: nothing within the cameras' close range; NaN or
  /// -inf: non-finite, decided as contact with kCauseNonFinite; negative: contact.
  double min_distance_m{std::numeric_limits<double>::infinity()};
};

struct SafetyInput {
  MonoTimeNs stamp_ns{0};
  std::span<const PredictedTrack> tracks;  ///< Predictor::tracks() of this cycle
  bool plan_available{false};              ///< false: no plan, current velocity held
  std::span<const PlannedPose> plan;
  Twist2D velocity;                   ///< the robot's current velocity, base frame
  std::uint32_t fail_safe_causes{0};  ///< FailSafeCause bits from the caller
  CloseRangeInput close_range;
  /// This cycle's occupied grid cells (FusionCycle::occupied_discs()), base frame: the
  /// raw-occupancy backstop. Empty: none (a test of tracks alone).
  OccupiedCellDiscs occupied;
  /// Bit i: sensor i (Track::sensor_mask) is a depth camera, for depth_intrusion_distance_m.
  /// 0: none (every obstacle keeps intrusion_distance_m).
  std::uint32_t depth_sensor_mask{0};
  /// The arm (with an ArmEnvelope given to the constructor, else ignored): its joint positions
  /// by robot-model joint index (ArmEnvelope::joint_count() entries), measured at arm_stamp_ns.
  std::span<const double> arm_positions;
  /// Measurement time of arm_positions: a newer stamp than the last one is a new sample, and
  /// the joint velocities are the difference of the last two samples. 0: a fixed pose, not
  /// measured (no joint-state input), standing still.
  MonoTimeNs arm_stamp_ns{0};
  /// The joints the plan moves (PlannedTrajectory.joint_names), by robot-model joint index;
  /// empty: the plan carries no joints, the arm is held at arm_positions along the sweep.
  std::span<const std::uint16_t> plan_joints;
  /// plan.size() rows of plan_joints.size() positions, row i the arm at plan[i] [rad or m].
  std::span<const double> plan_joint_positions;
};

/// What the decision found for one obstacle.
struct ObstacleAssessment {
  std::uint64_t track_id{0};  ///< 0 for the close-range distance
  bool close_range{false};
  bool occupancy{false};           ///< the raw occupied cells (the nearest one), track_id 0
  bool non_finite{false};          ///< a non-finite value, decided as contact
  bool moving{false};              ///< decided on with its prediction
  double current_distance_m{0.0};  ///< D(0) [m]
  double min_distance_m{0.0};      ///< min_k D(t_k) over the horizon [m]
  double time_to_collision_s{std::numeric_limits<double>::infinity()};  ///< first D <= 0 [s]
  double equivalent_separation_m{0.0};                                  ///< d_eq [m]
  double human_speed_mps{0.0};                                          ///< v_h used [m/s]
  double intrusion_distance_m{0.0};                                     ///< C used [m]
  double required_separation_m{0.0};  ///< S_p at the current speed [m]
  double speed_scale{1.0};            ///< 1 RUN, 0 STOP
  SafetyCommand command{SafetyCommand::kRun};
};

struct SafetyOutput {
  SafetyCommand command{SafetyCommand::kProtectiveStop};  ///< after fail-safe and hysteresis
  double speed_scale{0.0};                                ///< 1 RUN, 0 PROTECTIVE_STOP
  SafetyCommand decided_command{SafetyCommand::kProtectiveStop};  ///< this cycle, before them
  double decided_speed_scale{0.0};
  bool has_reason{false};     ///< an obstacle set decided_command (false: RUN, or no obstacle)
  ObstacleAssessment reason;  ///< the obstacle that set decided_command
  std::uint32_t fail_safe_causes{0};  ///< effective causes (input plus kMissingPlan)
  bool fail_safe_active{false};
  bool release_pending{false};  ///< a less restrictive command is waiting for its hold time
  PlanStatus plan_status{PlanStatus::kAbsent};
  bool velocity_held{true};     ///< the sweep used the current velocity, not the plan
  double robot_speed_mps{0.0};  ///< v_r [m/s]
  double arm_speed_mps{0.0};    ///< v_arm, the arm's share of v_r [m/s]
  double min_stationary_distance_m{std::numeric_limits<double>::infinity()};        ///< now [m]
  double min_stationary_swept_distance_m{std::numeric_limits<double>::infinity()};  ///< plan [m]
  std::uint64_t obstacles_not_reported{0};        ///< beyond max_obstacles (still decided on)
  std::span<const ObstacleAssessment> obstacles;  ///< valid until the next decide()
};

/// Intrusion distance C of ISO 13855:2010, 6.3 (a detection zone parallel to the direction of
/// approach, as a horizontal lidar plane is): C = 1200 mm - 0.4 H for the plane at height H above
/// the floor, not less than 850 mm, i.e. 850 mm from H = 875 mm on. The standard allows H only
/// within 0..1000 mm (and H >= 15 (d - 50) mm for the detection capability d); H is clamped to
/// that range, so a plane above 1 m gets the 850 mm minimum, not less (a person may pass under
/// it: the standard does not cover it). ISO 13855:2024 keeps 1200 mm whatever H; this follows
/// the 2010 formula the product cites [m].
double iso13855_intrusion_distance_m(double detection_height_m);
/// The C every lidar detection is covered by: the largest of iso13855_intrusion_distance_m()
/// over the planes, that of the lowest plane (an obstacle may be seen by one plane only, the
/// lowest: a person's feet, while the arm reaches 1.2 m - 0.4 H ahead of them). No plane: 1.2 m
/// (the plane at the floor). A configured C below this is an unsafe setting [m].
double standard_intrusion_distance_m(std::span<const double> lidar_heights_m);

/// S_p at robot speed v_r and human speed v_h (formula above) [m].
double protective_separation_m(const SafetyDecisionParams& p, double robot_speed_mps,
                               double human_speed_mps);
/// Largest robot speed whose S_p does not exceed `separation_m`; negative when even a standing
/// robot is too close (d < v_h T_r + C_tot) [m/s].
double max_robot_speed_mps(const SafetyDecisionParams& p, double separation_m,
                           double human_speed_mps);
/// Checks a plan (see above); never reads beyond the span.
PlanStatus validate_plan(const SafetyDecisionParams& p, std::span<const PlannedPose> plan);

class SafetyDecision {
 public:
  /// `prediction` gives the step times the robot is swept at: the Predictor's params (tracks
  /// with fewer steps are compared over those; a track without steps is decided as in contact).
  /// `polygon`: footprint vertices in the base frame, in order (fewer than 3: the rectangle of
  /// params.footprint).
  /// `arm`: the arm's envelope (copied; its robot model must outlive the decision), or none.
  /// @note Allocates everything here; decide() never allocates.
  SafetyDecision(const SafetyDecisionParams& params, const PredictionParams& prediction,
                 std::span<const Eigen::Vector2d> polygon = {}, const ArmEnvelope* arm = nullptr);

  /// One cycle. The output's spans are valid until the next call.
  const SafetyOutput& decide(const SafetyInput& input);

  /// Forgets the hysteresis state (the next command is output at once).
  void reset();

  std::span<const Eigen::Vector2d> footprint() const { return polygon_; }
  /// Robot poses of the last sweep, at the prediction's step times.
  std::span<const Pose2D> swept_poses() const { return poses_; }
  const SafetyDecisionParams& params() const { return params_; }

 private:
  struct Decided {
    SafetyCommand command{SafetyCommand::kRun};
    double scale{1.0};
  };

  void sweep(const SafetyInput& input, bool use_plan);
  /// The arm's part of the sweep: positions now and their measured velocity, discs per step,
  /// their motion between steps, the planned arm speed. @return causes it found.
  std::uint32_t update_arm(const SafetyInput& input);
  void sweep_arm(const SafetyInput& input, bool use_plan);
  /// Bound of the arm's speed along the plan's segments up to T_r [m/s].
  double planned_arm_speed(const SafetyInput& input);
  bool plan_joints_fit(const SafetyInput& input) const;
  /// The arm's discs at sweep pose k (empty without an arm).
  std::span<const RobotDisc> arm_at(std::size_t k) const;
  /// The disc lies within the footprint (then it never sets a distance).
  bool inside_footprint(const RobotDisc& d) const;
  /// Distance of a footprint-frame point to the polygon's edges; `inside` says which side.
  double polygon_boundary_distance(const Eigen::Vector2d& q, bool& inside) const;
  /// b - a, the short way round for a continuous joint j.
  double joint_delta(std::size_t j, double a, double b) const;
  ObstacleAssessment assess(const PredictedTrack& track, double robot_speed) const;
  /// The raw occupied cells as one stationary obstacle at the floor speed (the least d_eq).
  ObstacleAssessment assess_occupancy(const OccupiedCellDiscs& cells, double robot_speed) const;
  /// An obstacle in contact at the floor speed (a non-finite value: `non_finite`).
  ObstacleAssessment contact(double robot_speed, bool non_finite) const;
  /// With `full_view`, the depth camera's C (see above).
  void decide_command(ObstacleAssessment& a, double robot_speed, bool full_view = false) const;
  /// Distance of a base-frame point to the robot (footprint and arm discs) at sweep pose k (0
  /// inside).
  double distance_to_footprint(std::size_t k, const Eigen::Vector2d& point) const;
  Decided apply_hysteresis(const Decided& candidate, MonoTimeNs stamp_ns);

  SafetyDecisionParams params_;
  SafetyDecisionParams full_view_params_;  ///< params_ with the depth camera's C
  std::uint32_t depth_sensor_mask_{0};     ///< this cycle's
  double step_s_{0.1};
  std::vector<Eigen::Vector2d> polygon_;
  double circumradius_m_{0.0};  ///< of the footprint
  double reach_m_{0.0};         ///< of footprint and arm, this cycle
  bool rectangle_{true};        ///< footprint from params.footprint: closed-form distance
  std::vector<Pose2D> poses_;   ///< robot at t_k
  /// Where t_k falls in the plan: -1 before its first pose, i < n - 1 between poses i and i + 1
  /// (at fraction plan_u_), n - 1 held at its end. Set by sweep() with a plan.
  std::vector<std::ptrdiff_t> plan_segment_;
  std::vector<double> plan_u_;
  // The arm: all sized in the constructor.
  std::optional<ArmEnvelope> arm_envelope_;
  std::vector<bool> continuous_;       ///< by joint index
  std::vector<double> arm_now_;        ///< joint positions this cycle
  std::vector<double> arm_q_;          ///< scratch: positions at t_k
  std::vector<double> arm_qdot_;       ///< scratch: velocities at t_k
  std::vector<double> last_q_;         ///< last measured sample
  MonoTimeNs last_arm_stamp_ns_{0};    ///< 0: none
  std::vector<double> measured_qdot_;  ///< from the last two samples
  bool measured_known_{false};
  std::vector<RobotDisc> arm_discs_;           ///< steps x discs; row 0 only when held
  bool arm_non_finite_{false};                 ///< a disc of this cycle's arm sweep is not finite
  std::vector<std::size_t> arm_kept_;          ///< discs of each row outside the footprint (used)
  std::vector<RobotDisc> arm_row_;             ///< scratch: every disc at t_k
  std::vector<RobotDisc> arm_prev_row_;        ///< and at t_(k-1)
  std::size_t arm_stride_{0};                  ///< discs from one step to the next: 0 held
  std::vector<double> arm_motion_;             ///< largest disc motion from step k - 1 to k [m]
  double planned_arm_speed_{0.0};              ///< this cycle [m/s]
  std::vector<Eigen::Matrix2d> to_footprint_;  ///< R(yaw_k)^T
  std::vector<Eigen::Vector2d> origin_;        ///< (x_k, y_k)
  std::vector<double> sample_margin_;          ///< robot part of the sampling margin at t_k [m]
  std::vector<ObstacleAssessment> assessments_;
  SafetyOutput output_;

  bool have_output_{false};
  Decided current_;
  bool pending_{false};
  MonoTimeNs pending_since_ns_{0};
  Decided pending_worst_;
};

}  // namespace safetrack
