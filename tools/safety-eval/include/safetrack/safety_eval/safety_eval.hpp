#pragma once
// The safety scenarios: the simulated robot's lidars and odometry drive the whole pipeline in
// process (FusionCycle -> Predictor -> SafetyDecision, docs/SAFETY.md), and every cycle's command
// is scored against the simulator's ground truth.
//
// Per cycle at scenario time t (fusion rate of the rig):
//  - sensors and fusion by eval::run_simulation (tools/eval, as eval::run_scenario): every lidar
//    scan due by t, at the lidar's own rate and phase, into a FusionCycle; the (noisy)
//    odometry's motion since the last cycle as ego-motion;
//  - Predictor::predict(tracker, assume_stationary) and SafetyDecision::decide with
//      plan     the simulator's known robot motion over the horizon (plus plan_extra_s), sampled
//               every prediction step, in the current base frame: T_base(t)^-1 T_base(t + t_k);
//      velocity the odometry's motion over the last cycle divided by its duration (zero at the
//               first cycle);
//      occupied the fusion grid's occupied cells (the raw-occupancy backstop, as the daemon);
//      no fail-safe causes (every simulated sensor is fresh);
//  - truth: for every person (dynamic ground-truth object) the separation between the robot's
//    footprint at its true pose and the person's shapes (legs, torso, carried things) in the
//    plane, and S_p(v_r, v_h) of the decision's parameters with the robot's true speed v_r (the
//    fastest footprint point) and the person's true speed v_h. A cycle with separation < S_p is a
//    violation; one whose command is RUN a RUN violation (the goal: none).
//
// OPEN LOOP (default): the command is applied to nothing. The simulated robot keeps its scripted
// motion, so after a SLOW or STOP the true separation keeps shrinking as if the robot had not
// obeyed; the reported times of the first SLOW/STOP and the RUN violations are what matters, the
// minimum separation is that of the scripted run.
// CLOSED LOOP (SafetyRunParams::closed_loop): the world runs with SimWorld::enable_closed_loop,
// braking like the reference robot (its robot_reaction_time_s and braking_decel_mps2). After each
// cycle at t the command (RUN 1, SLOW its scale, PROTECTIVE_STOP 0) is given to the robot and it
// is advanced to the next cycle's time, so the next scans, the odometry (and with it v_r) and the
// truth follow the obeying robot; the minimum separation is the one it reaches. The plan is the
// scripted path from the robot's progress on, at the scripted speed (what a planner that does not
// know of the override would publish).
#include <cstdint>
#include <limits>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "safetrack/core/expected.hpp"
#include "safetrack/core/fusion_cycle.hpp"
#include "safetrack/core/prediction.hpp"
#include "safetrack/core/safety_decision.hpp"
#include "safetrack/eval/evaluation.hpp"

namespace safetrack::safety_eval {

/// The scenarios of the safety evaluation, in report order: crossing, handover, walk_past,
/// clutter, static_only.
std::span<const std::string_view> safety_scenarios();
/// Scenarios where nobody comes near the robot: every SLOW or STOP there is a false alarm.
bool nobody_comes_near(std::string_view scenario);
/// Scenario time simulated when SafetyRunParams::duration_s is 0 [s].
double default_duration_s(std::string_view scenario);

/// One cycle of a run, kept with SafetyRunParams::keep_trace.
struct CycleRecord {
  double t_s{0.0};
  SafetyCommand command{SafetyCommand::kRun};  ///< output (after hysteresis)
  double speed_scale{1.0};
  double robot_speed_mps{0.0};   ///< v_r the decision used (from odometry)
  double true_speed_scale{1.0};  ///< the simulated robot's actual scale (1 in open loop)
  bool has_reason{false};
  std::uint64_t reason_track{0};
  bool reason_moving{false};
  bool reason_is_person{false};  ///< the reason track lies within 0.5 m of a person's truth
  char reason_state{'-'};        ///< t(entative), c(onfirmed), o (coasting)
  double reason_radius_m{0.0};   ///< its cells' disc radius now (enlargement) [m]
  double reason_speed_mps{0.0};  ///< its tracked speed [m/s]
  double reason_x_m{0.0};        ///< reason track position, base frame [m]
  double reason_y_m{0.0};
  double reason_distance_m{0.0};    ///< D(0) [m]
  double reason_equivalent_m{0.0};  ///< d_eq [m]
  double reason_required_m{0.0};    ///< S_p the decision compared with [m]
  double person_separation_m{std::numeric_limits<double>::infinity()};  ///< true, nearest [m]
  double person_sp_m{std::numeric_limits<double>::infinity()};          ///< S_p of that person [m]
  int moving_tracks{0};
  int tracks{0};
};

struct SafetyRunParams {
  /// How the robot's current velocity is taken from the odometry: its motion over this many
  /// fusion cycles divided by their duration (1: the last cycle only; a real base reports wheel
  /// velocities, not differentiated drift).
  int velocity_window_cycles{5};
  double duration_s{0.0};  ///< scenario time simulated; 0: default_duration_s() [s]
  std::uint64_t seed{1};   ///< sensor and odometry noise
  eval::SimRig rig{eval::SimRig::demo_robot()};
  FusionParams fusion{};
  PredictionParams prediction{};
  SafetyDecisionParams decision{};  ///< assume_stationary chooses the comparison run
  /// The parameters S_p is scored with (T_r, a, C, Z_d, Z_r; v_h is the true speed); absent:
  /// the decision's. Lets a weakened decision be scored against the real robot's numbers.
  std::optional<SafetyDecisionParams> reference{};
  double plan_extra_s{0.5};  ///< the plan reaches this far beyond the horizon [s]
  bool closed_loop{false};   ///< the robot obeys the commands (see above)
  /// The grid's occupied cells enter the decision (SafetyInput::occupied), as in the daemon;
  /// false: tracks alone (the decision before the raw-occupancy backstop, for comparison).
  bool occupancy_backstop{true};
  bool keep_trace{false};  ///< fill SafetyReport::trace
};

struct SafetyReport {
  std::string scenario;
  bool assume_stationary{false};
  bool closed_loop{false};  ///< the robot obeyed the commands
  double duration_s{0.0};   ///< scenario time simulated [s]
  /// The robot's path parameter at the end (scripted time; = duration_s in open loop) [s], and
  /// the distance it travelled along its path [m].
  double robot_progress_s{0.0};
  double robot_path_m{0.0};
  std::uint64_t cycles{0};
  std::uint64_t run_cycles{0};
  std::uint64_t slow_cycles{0};
  std::uint64_t stop_cycles{0};
  std::optional<double> first_slow_s;  ///< first cycle whose (output) command is SLOW [s]
  std::optional<double> first_stop_s;  ///< first PROTECTIVE_STOP [s]
  bool has_person{false};              ///< a dynamic object appears in the scenario
  /// Smallest true separation footprint <-> person over the run, and when [m], [s].
  double min_person_separation_m{std::numeric_limits<double>::infinity()};
  double min_person_separation_t_s{0.0};
  /// The footprint touched a person (true separation 0 in some cycle).
  bool contact{false};
  /// Smallest true separation footprint <-> any object (furniture too) [m].
  double min_object_separation_m{std::numeric_limits<double>::infinity()};
  std::uint64_t sp_violation_cycles{0};        ///< separation < S_p, whatever the command
  std::optional<double> first_sp_violation_s;  ///< first of those [s]
  std::uint64_t sp_violation_run_cycles{0};    ///< separation < S_p while the command was RUN
  std::optional<double> first_sp_violation_run_s;
  /// Smallest separation - S_p over the RUN cycles with a person (< 0: a RUN violation) [m].
  double min_run_margin_m{std::numeric_limits<double>::infinity()};
  std::uint64_t max_tracks{0};  ///< most tracks in one cycle
  /// First SLOW / STOP whose reason is a person's track (not furniture) [s].
  std::optional<double> first_person_slow_s;
  std::optional<double> first_person_stop_s;
  std::vector<CycleRecord> trace;  ///< with keep_trace
};

/// Runs `scenario` through the pipeline (see above). @return an error for an unknown scenario.
Expected<SafetyReport, std::string> run_safety_scenario(std::string_view scenario,
                                                        const SafetyRunParams& params = {});

/// Separation in the plane between the robot footprint (rectangle of `fp`) at `robot` (world
/// frame) and a simulator shape (world frame); 0 when they overlap [m].
double footprint_separation_m(const RobotFootprintParams& fp, const Pose2D& robot,
                              const sim::Shape& shape);

/// One row per report: scenario, method, first SLOW/STOP, separation, S_p violations, cycles.
std::string format_table(std::span<const SafetyReport> reports);
/// A report's trace, one line per cycle.
std::string format_trace(const SafetyReport& report);
/// The same as one JSON document, with the settings.
std::string format_json(std::span<const SafetyReport> reports, const SafetyRunParams& params);

}  // namespace safetrack::safety_eval
