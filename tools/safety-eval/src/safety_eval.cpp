#include "safetrack/safety_eval/safety_eval.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <map>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "safetrack/core/hypotheses.hpp"
#include "safetrack/core/pose2d.hpp"
#include "safetrack/drivers/sim/sim_world.hpp"

namespace safetrack::safety_eval {
namespace {

struct ScenarioSetting {
  std::string_view name;
  double duration_s;
  bool nobody_near;
};
constexpr std::array<ScenarioSetting, 5> kScenarios{{
    {"crossing", 12.0, false},
    {"handover", 16.0, false},
    {"walk_past", 16.0, true},
    {"clutter", 30.0, true},
    {"static_only", 10.0, true},
}};
constexpr std::array<std::string_view, kScenarios.size()> kNames = [] {
  std::array<std::string_view, kScenarios.size()> n{};
  for (std::size_t i = 0; i < kScenarios.size(); ++i) n[i] = kScenarios[i].name;
  return n;
}();

struct V {
  double x, y;
};

/// Distance of a point to the axis-aligned rectangle [-rear, front] x [-right, left] (0 inside).
double point_to_rect(double x, double y, double front, double rear, double left, double right) {
  const double dx = std::max({-rear - x, 0.0, x - front});
  const double dy = std::max({-right - y, 0.0, y - left});
  return std::hypot(dx, dy);
}

/// Point (world) in the frame of `T` (world pose of the frame).
V to_frame(const Pose2D& T, double x, double y) {
  const double c = std::cos(T.yaw_rad);
  const double s = std::sin(T.yaw_rad);
  const double dx = x - T.x_m;
  const double dy = y - T.y_m;
  return {c * dx + s * dy, -s * dx + c * dy};
}

double cross(V o, V a, V b) {
  return (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x);
}

bool segments_cross(V a, V b, V c, V d) {
  const double d1 = cross(c, d, a);
  const double d2 = cross(c, d, b);
  const double d3 = cross(a, b, c);
  const double d4 = cross(a, b, d);
  return ((d1 > 0.0) != (d2 > 0.0)) && ((d3 > 0.0) != (d4 > 0.0));
}

double circumradius(const RobotFootprintParams& fp) {
  return std::hypot(std::max(std::abs(fp.front_m), std::abs(fp.rear_m)),
                    std::max(std::abs(fp.left_m), std::abs(fp.right_m)));
}

}  // namespace

std::span<const std::string_view> safety_scenarios() {
  return kNames;
}

bool nobody_comes_near(std::string_view scenario) {
  for (const ScenarioSetting& s : kScenarios) {
    if (s.name == scenario) return s.nobody_near;
  }
  return false;
}

double default_duration_s(std::string_view scenario) {
  for (const ScenarioSetting& s : kScenarios) {
    if (s.name == scenario) return s.duration_s;
  }
  return 20.0;
}

double footprint_separation_m(const RobotFootprintParams& fp, const Pose2D& robot,
                              const sim::Shape& shape) {
  const double f = fp.front_m;
  const double r = fp.rear_m;
  const double l = fp.left_m;
  const double rt = fp.right_m;
  if (shape.kind == sim::Shape::Kind::kCircle) {
    const V c = to_frame(robot, shape.cx_m, shape.cy_m);
    return std::max(0.0, point_to_rect(c.x, c.y, f, r, l, rt) - shape.radius_m);
  }
  // Box: both are convex; apart, the distance is reached at a corner of one of them.
  const Pose2D box_pose{shape.cx_m, shape.cy_m, shape.yaw_rad};
  const double bc = std::cos(shape.yaw_rad);
  const double bs = std::sin(shape.yaw_rad);
  std::array<V, 4> box{};      // box corners in the robot frame
  std::array<V, 4> robot_c{};  // robot corners in the box frame
  const std::array<V, 4> unit{{{1, 1}, {-1, 1}, {-1, -1}, {1, -1}}};
  for (std::size_t i = 0; i < 4; ++i) {
    const double lx = unit[i].x * shape.half_x_m;
    const double ly = unit[i].y * shape.half_y_m;
    box[i] = to_frame(robot, shape.cx_m + bc * lx - bs * ly, shape.cy_m + bs * lx + bc * ly);
  }
  const std::array<V, 4> rect{{{f, l}, {-r, l}, {-r, -rt}, {f, -rt}}};
  const double rc = std::cos(robot.yaw_rad);
  const double rs = std::sin(robot.yaw_rad);
  for (std::size_t i = 0; i < 4; ++i) {
    robot_c[i] = to_frame(box_pose, robot.x_m + rc * rect[i].x - rs * rect[i].y,
                          robot.y_m + rs * rect[i].x + rc * rect[i].y);
  }
  double d = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < 4; ++i) {
    d = std::min(d, point_to_rect(box[i].x, box[i].y, f, r, l, rt));
    d = std::min(d, point_to_rect(robot_c[i].x, robot_c[i].y, shape.half_x_m, shape.half_x_m,
                                  shape.half_y_m, shape.half_y_m));
    for (std::size_t j = 0; j < 4; ++j) {
      if (segments_cross(box[i], box[(i + 1) % 4], rect[j], rect[(j + 1) % 4])) return 0.0;
    }
  }
  return d;
}

Expected<SafetyReport, std::string> run_safety_scenario(std::string_view scenario,
                                                        const SafetyRunParams& params) {
  auto world_or = sim::SimWorld::from_scenario(scenario);
  if (!world_or) return Unexpected{world_or.error()};
  // Mutable for the closed loop: on_cycle advances the robot between run_simulation's cycles.
  sim::SimWorld world = std::move(*world_or);
  const eval::SimRig& rig = params.rig;
  if (!(rig.fusion_rate_hz > 0.0)) return Unexpected{std::string("fusion rate must be > 0")};
  const double duration =
      params.duration_s > 0.0 ? params.duration_s : default_duration_s(scenario);

  // Sensors and fusion: eval::run_simulation, as eval::run_scenario.
  eval::CyclePipeline<FusionCycle> pipeline(params.fusion, eval::max_points_per_sensor(rig));
  FusionCycle& cycle = pipeline.cycle();

  // Prediction and decision.
  Predictor predictor(params.prediction, GridGeometry::of(params.fusion.grid));
  SafetyDecision decision(params.decision, params.prediction);
  const bool stationary = params.decision.assume_stationary;
  const double step = params.prediction.step_s;
  const int plan_steps = static_cast<int>(
      std::ceil((params.prediction.horizon_s + params.plan_extra_s) / step - 1e-9));
  std::vector<PlannedPose> plan(static_cast<std::size_t>(plan_steps) + 1);

  // Truth.
  const SafetyDecisionParams& reference = params.reference ? *params.reference : params.decision;
  const RobotFootprintParams& fp = reference.footprint;
  if (params.closed_loop) {
    // The simulated robot brakes as the S_p it is scored with assumes.
    world.enable_closed_loop(
        sim::RobotBrakingParams{reference.robot_reaction_time_s, reference.braking_decel_mps2});
  }
  const double robot_radius = circumradius(fp);
  std::vector<sim::Shape> shapes;
  shapes.reserve(world.max_shapes());
  struct PersonTruth {
    double speed_mps{0.0};
    double separation_m{std::numeric_limits<double>::infinity()};
  };
  std::map<std::uint32_t, PersonTruth> people;

  SafetyReport report;
  report.scenario = std::string(scenario);
  report.assume_stationary = stationary;
  report.closed_loop = params.closed_loop;
  const double dt = 1.0 / rig.fusion_rate_hz;
  const auto window = static_cast<std::size_t>(std::max(1, params.velocity_window_cycles));
  std::vector<Pose2D> odom_history;  // the last `window` + 1 odometry poses, oldest first
  odom_history.reserve(window + 1);
  const auto on_cycle = [&](const eval::SimCycle& c) {
    const double t = c.t_s;
    if (odom_history.size() == window + 1) odom_history.erase(odom_history.begin());
    odom_history.push_back(c.odometry_pose);
    Twist2D velocity;
    if (odom_history.size() > 1) {
      const Pose2D m = relative_motion(odom_history.front(), odom_history.back());
      const double span = dt * static_cast<double>(odom_history.size() - 1);
      velocity = Twist2D{m.x_m / span, m.y_m / span, m.yaw_rad / span};
    }
    report.max_tracks = std::max<std::uint64_t>(report.max_tracks, cycle.tracks().size());

    predictor.predict(cycle, stationary);
    const Pose2D& now = c.true_pose;
    const double progress = world.robot_progress_s(t);  // t in open loop
    for (std::size_t i = 0; i < plan.size(); ++i) {
      const double tk = step * static_cast<double>(i);
      plan[i] = PlannedPose{tk, relative_motion(now, world.robot_pose_at_progress(progress + tk))};
    }
    SafetyInput in;
    in.stamp_ns = c.stamp_ns;
    in.tracks = predictor.tracks();
    if (params.occupancy_backstop) in.occupied = cycle.occupied_discs();
    in.plan_available = true;
    in.plan = plan;
    in.velocity = velocity;
    const SafetyOutput& out = decision.decide(in);
    ++report.cycles;

    // Truth at t: every person's separation from the footprint at the true pose, and S_p.
    people.clear();
    const std::vector<sim::TruthObject> truth = world.truth_at(t);
    for (const sim::TruthObject& o : truth) {
      if (o.dynamic) people[o.id].speed_mps = std::hypot(o.vx_mps, o.vy_mps);
    }
    world.shapes_at(t, shapes);
    for (const sim::Shape& s : shapes) {
      const double d = footprint_separation_m(fp, now, s);
      report.min_object_separation_m = std::min(report.min_object_separation_m, d);
      const auto it = people.find(s.object_id);
      if (it != people.end()) it->second.separation_m = std::min(it->second.separation_m, d);
    }
    const Twist2D robot_twist = world.robot_twist(t);
    const double v_r = std::hypot(robot_twist.vx_mps, robot_twist.vy_mps) +
                       std::abs(robot_twist.wz_radps) * robot_radius;
    CycleRecord rec;
    rec.t_s = t;
    rec.command = out.command;
    rec.speed_scale = out.speed_scale;
    rec.robot_speed_mps = out.robot_speed_mps;
    rec.true_speed_scale = world.robot_speed_scale(t);
    double margin = std::numeric_limits<double>::infinity();
    for (const auto& [id, p] : people) {
      report.has_person = true;
      if (p.separation_m <= 0.0) report.contact = true;
      if (p.separation_m < report.min_person_separation_m) {
        report.min_person_separation_m = p.separation_m;
        report.min_person_separation_t_s = t;
      }
      const double sp = protective_separation_m(reference, v_r, p.speed_mps);
      if (p.separation_m - sp < margin) {
        margin = p.separation_m - sp;
        rec.person_separation_m = p.separation_m;
        rec.person_sp_m = sp;
      }
    }
    for (const Track& tr : cycle.tracks()) {
      ++rec.tracks;
      rec.moving_tracks += tr.is_moving ? 1 : 0;
    }
    if (out.has_reason) {
      rec.has_reason = true;
      rec.reason_track = out.reason.track_id;
      rec.reason_moving = out.reason.moving;
      rec.reason_distance_m = out.reason.current_distance_m;
      rec.reason_equivalent_m = out.reason.equivalent_separation_m;
      rec.reason_required_m = out.reason.required_separation_m;
      for (const PredictedTrack& pt : predictor.tracks()) {
        if (pt.track_id == out.reason.track_id && !pt.steps.empty()) {
          rec.reason_radius_m = pt.steps.front().radius_m;
        }
      }
      for (const Track& tr : cycle.tracks()) {
        if (tr.id != out.reason.track_id) continue;
        rec.reason_x_m = tr.x_m;
        rec.reason_y_m = tr.y_m;
        rec.reason_state = tr.state == TrackState::kTentative   ? 't'
                           : tr.state == TrackState::kConfirmed ? 'c'
                                                                : 'o';
        rec.reason_speed_mps = std::hypot(tr.vx_mps, tr.vy_mps);
        const Pose2D w = compose(now, Pose2D{tr.x_m, tr.y_m, 0.0});
        for (const sim::TruthObject& o : truth) {
          if (o.dynamic && std::hypot(o.x_m - w.x_m, o.y_m - w.y_m) < 0.5) {
            rec.reason_is_person = true;
          }
        }
      }
    }
    switch (out.command) {
      case SafetyCommand::kRun:
        ++report.run_cycles;
        break;
      case SafetyCommand::kSlow:
        ++report.slow_cycles;
        if (!report.first_slow_s) report.first_slow_s = t;
        if (rec.reason_is_person && !report.first_person_slow_s) report.first_person_slow_s = t;
        break;
      case SafetyCommand::kProtectiveStop:
        ++report.stop_cycles;
        if (!report.first_stop_s) report.first_stop_s = t;
        if (rec.reason_is_person && !report.first_person_stop_s) report.first_person_stop_s = t;
        break;
    }
    if (margin < 0.0) {
      ++report.sp_violation_cycles;
      if (!report.first_sp_violation_s) report.first_sp_violation_s = t;
    }
    if (out.command == SafetyCommand::kRun) {
      report.min_run_margin_m = std::min(report.min_run_margin_m, margin);
      if (margin < 0.0) {
        ++report.sp_violation_run_cycles;
        if (!report.first_sp_violation_run_s) report.first_sp_violation_run_s = t;
      }
    }
    if (params.keep_trace) report.trace.push_back(rec);
    if (params.closed_loop) {
      // The command drives the robot until the next cycle, whose scans see it there.
      const double scale = out.command == SafetyCommand::kRun    ? 1.0
                           : out.command == SafetyCommand::kSlow ? out.speed_scale
                                                                 : 0.0;
      const double t_next = static_cast<double>(c.index + 1) * dt;
      world.advance_robot(std::max(0.0, t_next - world.robot_time_s()), scale);
    }
  };
  const auto cycles = eval::run_simulation(
      world, eval::SimulationParams{duration, params.seed, rig}, pipeline, on_cycle);
  if (!cycles) return Unexpected{cycles.error()};
  report.duration_s = static_cast<double>(report.cycles) * dt;
  report.robot_progress_s = world.robot_progress_s(report.duration_s);
  const Twist2D& script = world.robot_motion().twist;
  report.robot_path_m = report.robot_progress_s * std::hypot(script.vx_mps, script.vy_mps);
  return report;
}

namespace {

std::string opt_s(const std::optional<double>& v) {
  return v ? fmt::format("{:.2f}", *v) : std::string("-");
}

std::string metres(double v) {
  return std::isfinite(v) ? fmt::format("{:.2f}", v) : std::string("-");
}

}  // namespace

std::string format_table(std::span<const SafetyReport> reports) {
  std::string out = fmt::format(
      "{:<12} {:<11} {:<6} {:>7} {:>7} {:>8} {:>8} {:>7} {:>6} {:>7} {:>7} {:>8} {:>9} {:>5} "
      "{:>5} {:>5} {:>7} {:>6}  {}\n",
      "scenario", "method", "loop", "SLOW_s", "STOP_s", "pSLOW_s", "pSTOP_s", "minsep", "at_s",
      "min_obj", "Sp_viol", "viol@RUN", "RUNmargin", "RUN", "SLOW", "STOP", "contact", "path_m",
      "goal");
  for (const SafetyReport& r : reports) {
    std::string goal;
    if (r.has_person) {
      goal = r.sp_violation_run_cycles == 0 ? "ok: S_p never violated at RUN"
                                            : "FAIL: S_p violated at RUN";
    }
    if (nobody_comes_near(r.scenario)) {
      if (!goal.empty()) goal += "; ";
      goal += r.stop_cycles == 0 ? "ok: no STOP" : "FAIL: STOP with nobody near";
    }
    if (r.contact) goal += (goal.empty() ? "" : "; ") + std::string("FAIL: contact");
    out += fmt::format(
        "{:<12} {:<11} {:<6} {:>7} {:>7} {:>8} {:>8} {:>7} {:>6} {:>7} {:>7} {:>8} {:>9} {:>5} "
        "{:>5} {:>5} {:>7} {:>6.2f}  {}\n",
        r.scenario, r.assume_stationary ? "stationary" : "prediction",
        r.closed_loop ? "closed" : "open", opt_s(r.first_slow_s), opt_s(r.first_stop_s),
        opt_s(r.first_person_slow_s), opt_s(r.first_person_stop_s),
        metres(r.min_person_separation_m),
        r.has_person ? fmt::format("{:.2f}", r.min_person_separation_t_s) : std::string("-"),
        metres(r.min_object_separation_m), r.sp_violation_cycles, r.sp_violation_run_cycles,
        metres(r.min_run_margin_m), r.run_cycles, r.slow_cycles, r.stop_cycles,
        r.has_person ? (r.contact ? "yes" : "no") : "-", r.robot_path_m, goal);
  }
  out +=
      "open loop: the command is applied to nothing, the simulated robot keeps its scripted "
      "motion; closed loop: the robot obeys each command (after its reaction time, braking at "
      "its deceleration).\n"
      "SLOW_s/STOP_s: scenario time of the first SLOW / PROTECTIVE_STOP output; pSLOW_s/pSTOP_s: "
      "the same, set by a track on a person (within 0.5 m of its truth); minsep: smallest "
      "true separation footprint-person [m] (at_s: when); min_obj: to any object [m]; Sp_viol: "
      "cycles with separation < S_p(true v_r, true v_h); viol@RUN: of those, with the command "
      "RUN; RUNmargin: smallest separation - S_p while RUN [m]; RUN/SLOW/STOP: cycles; contact: "
      "the footprint touched a person; path_m: distance the robot travelled along its path [m].\n";
  return out;
}

std::string format_trace(const SafetyReport& r) {
  std::string out = fmt::format(
      "# {} {} {} loop: t_s command scale v_r true_scale | reason: track state moving "
      "person speed x y radius D0 d_eq S_p | truth: person_sep S_p_true | tracks moving\n",
      r.scenario, r.assume_stationary ? "stationary" : "prediction",
      r.closed_loop ? "closed" : "open");
  for (const CycleRecord& c : r.trace) {
    const auto name = c.command == SafetyCommand::kRun    ? "RUN"
                      : c.command == SafetyCommand::kSlow ? "SLOW"
                                                          : "STOP";
    out += fmt::format("{:6.2f} {:<4} {:4.2f} {:4.2f} {:4.2f} |", c.t_s, name, c.speed_scale,
                       c.robot_speed_mps, c.true_speed_scale);
    if (c.has_reason) {
      out += fmt::format(
          " {:4} {} {:d} {:d} {:4.2f} {:6.2f} {:6.2f} r{:4.2f} {:5.2f} {:5.2f} {:5.2f} |",
          c.reason_track, c.reason_state, c.reason_moving, c.reason_is_person, c.reason_speed_mps,
          c.reason_x_m, c.reason_y_m, c.reason_radius_m, c.reason_distance_m, c.reason_equivalent_m,
          c.reason_required_m);
    } else {
      out += " - |";
    }
    out += fmt::format(" {} {} | {} {}\n", metres(c.person_separation_m), metres(c.person_sp_m),
                       c.tracks, c.moving_tracks);
  }
  return out;
}

std::string format_json(std::span<const SafetyReport> reports, const SafetyRunParams& params) {
  using nlohmann::json;
  auto opt = [](const std::optional<double>& v) { return v ? json(*v) : json(nullptr); };
  auto fin = [](double v) { return std::isfinite(v) ? json(v) : json(nullptr); };
  json rows = json::array();
  for (const SafetyReport& r : reports) {
    rows.push_back({{"scenario", r.scenario},
                    {"method", r.assume_stationary ? "stationary" : "prediction"},
                    {"assume_stationary", r.assume_stationary},
                    {"closed_loop", r.closed_loop},
                    {"duration_s", r.duration_s},
                    {"robot_progress_s", r.robot_progress_s},
                    {"robot_path_m", r.robot_path_m},
                    {"contact", r.contact},
                    {"cycles", r.cycles},
                    {"run_cycles", r.run_cycles},
                    {"slow_cycles", r.slow_cycles},
                    {"stop_cycles", r.stop_cycles},
                    {"first_slow_s", opt(r.first_slow_s)},
                    {"first_stop_s", opt(r.first_stop_s)},
                    {"first_person_slow_s", opt(r.first_person_slow_s)},
                    {"first_person_stop_s", opt(r.first_person_stop_s)},
                    {"has_person", r.has_person},
                    {"min_person_separation_m", fin(r.min_person_separation_m)},
                    {"min_person_separation_t_s",
                     r.has_person ? json(r.min_person_separation_t_s) : json(nullptr)},
                    {"min_object_separation_m", fin(r.min_object_separation_m)},
                    {"sp_violation_cycles", r.sp_violation_cycles},
                    {"first_sp_violation_s", opt(r.first_sp_violation_s)},
                    {"sp_violation_run_cycles", r.sp_violation_run_cycles},
                    {"first_sp_violation_run_s", opt(r.first_sp_violation_run_s)},
                    {"min_run_margin_m", fin(r.min_run_margin_m)},
                    {"nobody_comes_near", nobody_comes_near(r.scenario)},
                    {"max_tracks", r.max_tracks}});
  }
  const SafetyDecisionParams& d = params.decision;
  const json settings{{"seed", params.seed},
                      {"fusion_rate_hz", params.rig.fusion_rate_hz},
                      {"odometry_noise", params.rig.odometry_noise},
                      {"horizon_s", params.prediction.horizon_s},
                      {"step_s", params.prediction.step_s},
                      {"human_speed_floor_mps", d.human_speed_floor_mps},
                      {"reaction_time_s", d.reaction_time_s},
                      {"robot_reaction_time_s", d.robot_reaction_time_s},
                      {"braking_decel_mps2", d.braking_decel_mps2},
                      {"release_hold_s", d.release_hold_s},
                      {"loop", params.closed_loop ? "closed" : "open"}};
  return json{{"settings", settings}, {"scenarios", std::move(rows)}}.dump(2);
}

}  // namespace safetrack::safety_eval
