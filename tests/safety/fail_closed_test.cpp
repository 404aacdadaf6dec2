// The decision fails closed (issue 11): non-finite values are contact and named, raw occupied
// cells protect whether or not a track owns them, every track's speed enters as an upper
// confidence bound, and a randomized comparison with a brute-force oracle computed from the raw
// cells shows the command is never less restrictive than plain ISO separation.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>
#include <random>
#include <span>
#include <vector>

#include "alloc_counter.hpp"
#include "safetrack/core/fusion_grid.hpp"
#include "safetrack/core/prediction.hpp"
#include "safetrack/core/safety_decision.hpp"
#include "safety_test_support.hpp"

namespace safetrack {
namespace {

using test::cell_at;
using test::few_tracks;
using test::make_track;
using test::test_grid;

SafetyDecisionParams lenient() {
  SafetyDecisionParams p;
  p.plan_required = false;  // the velocity is held: no missing_plan hiding what is decided
  p.intrusion_distance_m = 0.1;
  return p;
}

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

// Motion allowed by a command: STOP < SLOW(s) < RUN.
double permissiveness(SafetyCommand c, double scale) {
  if (c == SafetyCommand::kProtectiveStop) return -1.0;
  return c == SafetyCommand::kSlow ? scale : 2.0;
}

struct Fixture {
  explicit Fixture(const SafetyDecisionParams& p = lenient())
      : predictor(few_tracks(), test_grid()), decision(p, few_tracks()) {}

  const SafetyOutput& decide(Twist2D velocity = {0.3, 0.0, 0.0}) {
    in.tracks = predictor.tracks();
    in.velocity = velocity;
    in.occupied = {cells, cell_radius};
    decision.reset();
    return decision.decide(in);
  }

  Predictor predictor;
  SafetyDecision decision;
  SafetyInput in;
  std::vector<Eigen::Vector2d> cells;
  double cell_radius{0.0};
};

// ---------------------------------------------------------------------------------------------
// Item 4: NaN fails closed.

// Before: a NaN position gave the distance +inf (std::min(inf, NaN)) and RUN.
TEST(FailClosed, NonFinitePredictedPositionIsContactAndNamed) {
  Fixture f;
  const std::array<PredictedStep, 1> steps{{{0.0, Eigen::Vector2d(kNaN, 1.0)}}};
  const std::array<Eigen::Vector2d, 1> offsets{Eigen::Vector2d::Zero()};
  PredictedTrack t;
  t.track_id = 9;
  t.steps = steps;
  t.shape_offsets = offsets;
  f.in.tracks = std::span<const PredictedTrack>(&t, 1);
  f.in.velocity = {0.3, 0.0, 0.0};
  const SafetyOutput& out = f.decision.decide(f.in);
  EXPECT_EQ(out.decided_command, SafetyCommand::kProtectiveStop);
  EXPECT_EQ(out.command, SafetyCommand::kProtectiveStop);
  EXPECT_TRUE(out.fail_safe_causes & kCauseNonFinite);
  EXPECT_EQ(fail_safe_cause_name(kCauseNonFinite), "non_finite");
  ASSERT_TRUE(out.has_reason);
  EXPECT_TRUE(out.reason.non_finite);
  EXPECT_EQ(out.reason.track_id, 9U);
  EXPECT_EQ(out.reason.current_distance_m, 0.0);
}

// Before: the predictor dropped a track with a non-finite state, and the decision never saw it.
TEST(FailClosed, PredictorKeepsANonFiniteTrackForTheDecision) {
  Fixture f;
  const std::array<GridCell, 1> cell{cell_at(4.0, 0.0)};
  EXPECT_FALSE(f.predictor.add(make_track(5, kNaN, 0.0, 0.0, 0.0, false), cell));
  EXPECT_EQ(f.predictor.counters().not_finite, 1U);
  ASSERT_EQ(f.predictor.tracks().size(), 1U);
  EXPECT_FALSE(f.predictor.tracks()[0].finite);
  const SafetyOutput& out = f.decide();
  EXPECT_EQ(out.command, SafetyCommand::kProtectiveStop);
  EXPECT_TRUE(out.fail_safe_causes & kCauseNonFinite);
  // A finite track far away stays RUN: the stop above is the NaN's.
  Fixture g;
  ASSERT_TRUE(g.predictor.add(make_track(5, 4.0, 0.0, 0.0, 0.0, false), cell));
  EXPECT_EQ(g.decide().command, SafetyCommand::kRun);
  EXPECT_EQ(g.decide().fail_safe_causes, 0U);
}

// "No camera / nothing computed" is explicit; a NaN or -inf distance is contact.
TEST(FailClosed, CloseRangeWithoutValueDiffersFromANonFiniteValue) {
  struct Case {
    CloseRangeInput input;
    SafetyCommand expected;
    bool non_finite;
  };
  const std::array<Case, 6> cases{{
      {{false, kNaN}, SafetyCommand::kRun, false},
      {{false, 0.0}, SafetyCommand::kRun, false},  // not available: the value is not read
      {{true, kInf}, SafetyCommand::kRun, false},  // nothing within the cameras' range
      {{true, 5.0}, SafetyCommand::kRun, false},
      {{true, kNaN}, SafetyCommand::kProtectiveStop, true},
      {{true, -kInf}, SafetyCommand::kProtectiveStop, true},
  }};
  for (const Case& c : cases) {
    Fixture f;
    f.in.close_range = c.input;
    const SafetyOutput& out = f.decide();
    EXPECT_EQ(out.command, c.expected) << c.input.available << " " << c.input.min_distance_m;
    EXPECT_EQ((out.fail_safe_causes & kCauseNonFinite) != 0, c.non_finite)
        << c.input.available << " " << c.input.min_distance_m;
  }
}

TEST(FailClosed, NonFiniteRobotSideValuesAreContact) {
  // Non-finite arm joint positions fail safe in the arm's sweep (joint_state_stale, the arm at
  // its home pose): ArmSweep.UnusableArmPositionsFailSafe.
  {
    Fixture f;
    const SafetyOutput& out = f.decide({kNaN, 0.0, 0.0});
    EXPECT_EQ(out.decided_command, SafetyCommand::kProtectiveStop);
    EXPECT_TRUE(out.fail_safe_causes & kCauseNonFinite);
    EXPECT_TRUE(out.fail_safe_causes & kCauseOdometryStale);
  }
  {
    Fixture f;
    f.cells = {{3.0, 0.0}, {kNaN, 1.0}};
    const SafetyOutput& out = f.decide();
    EXPECT_EQ(out.decided_command, SafetyCommand::kProtectiveStop);
    EXPECT_TRUE(out.fail_safe_causes & kCauseNonFinite);
  }
  {
    // The fail-safe command may be SLOW; a NaN is contact, so it stops all the same.
    SafetyDecisionParams p = lenient();
    p.fail_safe_command = SafetyCommand::kSlow;
    Fixture f(p);
    f.in.close_range = {true, kNaN};
    EXPECT_EQ(f.decide().command, SafetyCommand::kProtectiveStop);
  }
}

// ---------------------------------------------------------------------------------------------
// Item 3: the raw-occupancy backstop.

// Before: an occupied cell that no track owns (overflow, not yet born) was invisible.
TEST(FailClosed, UntrackedOccupiedCellsAreObstaclesAtTheFloorSpeed) {
  Fixture f;
  f.cell_radius = 0.5 * std::sqrt(2.0) * 0.1;
  f.cells = {{0.8, 0.0}};  // 0.4 m ahead of the front edge: within v_h T_r + C_tot
  const SafetyOutput& out = f.decide();
  EXPECT_EQ(out.decided_command, SafetyCommand::kProtectiveStop);
  ASSERT_TRUE(out.has_reason);
  EXPECT_TRUE(out.reason.occupancy);
  EXPECT_DOUBLE_EQ(out.reason.human_speed_mps, lenient().human_speed_floor_mps);
  EXPECT_NEAR(out.reason.current_distance_m, 0.4 - f.cell_radius, 1e-12);
  EXPECT_EQ(out.fail_safe_causes, 0U);

  // S_p(0.3 m/s, 1.6 m/s) = 1.01 m: a cell 1.1 m ahead is SLOW, one 7 m away RUN.
  f.cells = {{7.0, 0.0}, {0.4 + 0.9, 0.0}};
  EXPECT_EQ(f.decide().decided_command, SafetyCommand::kSlow);
  f.cells = {{7.0, 0.0}, {-6.0, 3.0}};
  EXPECT_EQ(f.decide().decided_command, SafetyCommand::kRun);
}

// A track refines a cell with its velocity; it never removes it: a track decided RUN (moving
// away) does not relax the cell it stands on.
TEST(FailClosed, ATrackNeverRemovesTheCellsItOwns) {
  Fixture f;
  const double x = 0.4 + 1.5;
  const std::array<GridCell, 1> cell{cell_at(x, 0.0)};
  ASSERT_TRUE(f.predictor.add(make_track(3, x, 0.0, 0.0, 0.0, false), cell));
  const SafetyOutput& tracks_only = f.decide();
  ASSERT_NE(tracks_only.decided_command, SafetyCommand::kProtectiveStop);
  const double tracks_only_scale =
      permissiveness(tracks_only.decided_command, tracks_only.decided_speed_scale);
  f.cells = {{0.8, 0.0}};  // the untracked part of the same object, nearer
  const SafetyOutput& out = f.decide();
  EXPECT_LT(permissiveness(out.decided_command, out.decided_speed_scale), tracks_only_scale);
  EXPECT_TRUE(out.reason.occupancy);
}

// The scene flags (static_background, dynamic_candidate, structure_id) are for subscribers: a
// track flagged as static background and not a dynamic candidate stops and slows the robot
// exactly as the same track without the flags, standing or moving, near or far.
TEST(FailClosed, SceneFlagsNeverChangeTheDecision) {
  struct Case {
    double x, vx;
    bool moving;
  };
  // 0.6 m ahead of the front edge (STOP), 0.8 to 1.2 m (SLOW), 7 m (RUN), one approaching.
  const std::array<Case, 6> cases{{{1.0, 0.0, false},
                                   {1.2, 0.0, false},
                                   {1.4, 0.0, false},
                                   {1.6, 0.0, false},
                                   {7.4, 0.0, false},
                                   {2.5, -1.0, true}}};
  std::array<int, 3> seen{};  // STOP, SLOW, RUN among the cases
  for (const Case& c : cases) {
    const std::array<GridCell, 1> cell{cell_at(c.x, 0.0)};
    Track plain = make_track(4, c.x, 0.0, c.vx, 0.0, c.moving);
    plain.dynamic_candidate = true;  // what an unflagged person-sized track would say
    Track background = plain;
    background.static_background = true;
    background.dynamic_candidate = false;
    background.structure_id = 2;
    Fixture a;
    ASSERT_TRUE(a.predictor.add(plain, cell));
    const SafetyOutput expected = a.decide();
    Fixture b;
    ASSERT_TRUE(b.predictor.add(background, cell));
    const SafetyOutput& out = b.decide();
    std::printf("x %.1f: command %d scale %.3f\n", c.x, static_cast<int>(out.decided_command),
                out.decided_speed_scale);
    EXPECT_EQ(out.decided_command, expected.decided_command) << "x = " << c.x;
    EXPECT_EQ(out.decided_speed_scale, expected.decided_speed_scale) << "x = " << c.x;
    EXPECT_EQ(out.reason.current_distance_m, expected.reason.current_distance_m) << "x = " << c.x;
    EXPECT_EQ(out.reason.track_id, expected.reason.track_id) << "x = " << c.x;
    ++seen[out.decided_command == SafetyCommand::kProtectiveStop ? 0
           : out.decided_command == SafetyCommand::kSlow         ? 1
                                                                 : 2];
  }
  EXPECT_GE(seen[0], 1) << "a case that stops";
  EXPECT_GE(seen[1], 1) << "a case that slows";
  EXPECT_GE(seen[2], 1) << "a case that runs";
}

TEST(FailClosed, NoAllocationWithThousandsOfOccupiedCells) {
  Fixture f;
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> xy(-8.0, 8.0);
  for (int i = 0; i < 5000; ++i) f.cells.emplace_back(xy(rng), xy(rng));
  f.decide();
  std::size_t allocations = 0;
  {
    test::AllocationCounter counter;
    for (int i = 0; i < 20; ++i) f.decide({0.1 * i, 0.0, 0.0});
    allocations = counter.allocations();
  }
  EXPECT_EQ(allocations, 0U);
}

// ---------------------------------------------------------------------------------------------
// Item 8: fast movers before "moving".

// Before: a track not (yet) classified moving got the 1.6 m/s floor whatever its speed.
TEST(FailClosed, AFastTrackNotClassifiedMovingGetsItsSpeedUpperBound) {
  // S_p(0.3, 1.6) = 1.01 m; a vehicle at 3 m/s (sigma 0.1: v_h = 3.2 m/s) needs 1.73 m.
  const double x = 0.4 + 1.3;
  const auto decide = [&](double sigmas) {
    SafetyDecisionParams p = lenient();
    p.speed_confidence_sigmas = sigmas;
    Fixture f(p);
    const std::array<GridCell, 1> cell{cell_at(x, 0.0)};
    f.predictor.add(make_track(4, x, 0.0, -3.0, 0.0, /*moving=*/false), cell);
    const SafetyOutput& out = f.decide();
    EXPECT_EQ(out.obstacles.size(), 1U);
    return std::pair{out.decided_command, out.obstacles[0].human_speed_mps};
  };
  const auto [command, v_h] = decide(2.0);
  EXPECT_NEAR(v_h, 3.0 + 2.0 * 0.1, 1e-12);
  EXPECT_NE(command, SafetyCommand::kRun);
  const auto [no_bound_command, no_bound_v_h] = decide(0.0);
  EXPECT_NEAR(no_bound_v_h, 3.0, 1e-12);  // the tracked speed itself, moving or not
  // A standing track with a converged velocity stays at the floor.
  SafetyDecisionParams p = lenient();
  Fixture f(p);
  const std::array<GridCell, 1> cell{cell_at(x, 0.0)};
  f.predictor.add(make_track(4, x, 0.0, 0.05, 0.0, /*moving=*/false), cell);
  const SafetyOutput& standing = f.decide();
  EXPECT_EQ(standing.decided_command, SafetyCommand::kRun);
  EXPECT_DOUBLE_EQ(standing.obstacles[0].human_speed_mps, p.human_speed_floor_mps);
}

// ---------------------------------------------------------------------------------------------
// The randomized comparison with a brute-force oracle.

struct OracleScene {
  std::vector<Eigen::Vector2d> cells;  // raw occupied cell centres
  double cell_radius{0.0};
  bool any_track_non_finite{false};
  Twist2D velocity;
  CloseRangeInput close_range;
};

// Plain ISO S_p at the floor speed, from the distance between the footprint (at the robot's
// pose now) and every raw cell; contact for anything non-finite.
std::pair<SafetyCommand, double> oracle(const SafetyDecisionParams& p, const OracleScene& s) {
  const RobotFootprintParams& f = p.footprint;
  const bool velocity_finite = std::isfinite(s.velocity.vx_mps) &&
                               std::isfinite(s.velocity.vy_mps) &&
                               std::isfinite(s.velocity.wz_radps);
  const double circumradius =
      std::hypot(std::max(f.front_m, f.rear_m), std::max(f.left_m, f.right_m));
  const double v_r = velocity_finite ? std::hypot(s.velocity.vx_mps, s.velocity.vy_mps) +
                                           std::abs(s.velocity.wz_radps) * circumradius
                                     : 0.0;
  double d = kInf;
  if (!velocity_finite || s.any_track_non_finite) d = 0.0;
  for (const Eigen::Vector2d& c : s.cells) {
    if (!c.allFinite()) {
      d = 0.0;
      continue;
    }
    const double dx = std::max({-f.rear_m - c.x(), 0.0, c.x() - f.front_m});
    const double dy = std::max({-f.right_m - c.y(), 0.0, c.y() - f.left_m});
    d = std::min(d, std::max(0.0, std::hypot(dx, dy) - s.cell_radius));
  }
  if (s.close_range.available) {
    const double c = s.close_range.min_distance_m;
    d = std::isnan(c) || c == -kInf ? 0.0 : std::min(d, std::max(0.0, c));
  }
  const double v_h = p.human_speed_floor_mps;
  const double reference = std::max(v_r, p.reference_speed_mps);
  if (d >= protective_separation_m(p, reference, v_h)) return {SafetyCommand::kRun, 1.0};
  const double allowed = max_robot_speed_mps(p, d, v_h);
  const double scale = reference > 0.0 ? std::clamp(allowed / reference, 0.0, 1.0) : 0.0;
  if (scale >= p.min_speed_scale && scale > 0.0) return {SafetyCommand::kSlow, scale};
  return {SafetyCommand::kProtectiveStop, 0.0};
}

TEST(FailClosed, NeverLessRestrictiveThanTheRawCellOracle) {
  const GridGeometry g = test_grid();
  std::mt19937_64 rng(20261220);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::uniform_int_distribution<int> cell_index(20, 139);  // within 6 m of the robot
  const auto chance = [&](double p) { return unit(rng) < p; };
  int non_run = 0;
  int non_finite_cases = 0;
  for (int iteration = 0; iteration < 3000; ++iteration) {
    SafetyDecisionParams p = lenient();
    p.reference_speed_mps = chance(0.3) ? 1.0 : 0.0;
    p.speed_confidence_sigmas = 2.0 * unit(rng);
    p.intrusion_distance_m = chance(0.5) ? 0.1 : 0.85;
    Fixture f(p);
    OracleScene s;
    s.cell_radius = 0.5 * std::sqrt(2.0) * g.resolution_m;
    std::vector<GridCell> grid_cells;
    const int n = std::uniform_int_distribution<int>(0, 40)(rng);
    for (int i = 0; i < n; ++i) {
      const GridCell c{static_cast<std::int16_t>(cell_index(rng)),
                       static_cast<std::int16_t>(cell_index(rng))};
      grid_cells.push_back(c);
      s.cells.emplace_back(g.center_x(c.ix), g.center_y(c.iy));
      if (chance(0.01)) s.cells.back().x() = kNaN;
    }
    // Tracks own some of the cells (or none: an object the tracker lost).
    const int tracks = n == 0 ? 0 : std::uniform_int_distribution<int>(0, 4)(rng);
    for (int i = 0; i < tracks; ++i) {
      const std::size_t first =
          std::uniform_int_distribution<std::size_t>(0, grid_cells.size() - 1)(rng);
      const std::size_t count = std::min<std::size_t>(grid_cells.size() - first, 3);
      const std::span<const GridCell> footprint(grid_cells.data() + first, count);
      Track t = make_track(static_cast<std::uint64_t>(i + 1), g.center_x(footprint[0].ix),
                           g.center_y(footprint[0].iy), 3.0 * unit(rng) - 1.5,
                           3.0 * unit(rng) - 1.5, chance(0.5), 0.05, 0.5 * unit(rng));
      if (chance(0.05)) t.x_m = kNaN;
      if (chance(0.03)) t.covariance[15] = kInf;
      s.any_track_non_finite =
          s.any_track_non_finite || !std::isfinite(t.x_m) || !std::isfinite(t.covariance[15]);
      f.predictor.add(t, footprint);
    }
    s.velocity = {1.5 * unit(rng), 0.2 * unit(rng) - 0.1, chance(0.3) ? unit(rng) - 0.5 : 0.0};
    if (chance(0.02)) s.velocity.wz_radps = kNaN;
    std::vector<PlannedPose> plan;
    if (chance(0.5) && std::isfinite(s.velocity.wz_radps)) {
      for (int k = 0; k <= 25; ++k) {  // straight at the current speed, or braking
        const double t = 0.1 * k;
        const double v = chance(0.5) ? s.velocity.vx_mps : s.velocity.vx_mps * (1.0 - t / 2.5);
        plan.push_back({t, {v * t, 0.0, 0.0}});
      }
      f.in.plan_available = true;
      f.in.plan = plan;
    }
    if (chance(0.4)) {
      const double r = unit(rng);
      s.close_range = {true, r < 0.05 ? kNaN : r < 0.1 ? -kInf : r < 0.15 ? kInf : 4.0 * r};
    }
    f.in.close_range = s.close_range;
    f.cells = s.cells;
    f.cell_radius = s.cell_radius;
    f.in.stamp_ns = iteration;
    const SafetyOutput& out = f.decide(s.velocity);
    const auto [expected, expected_scale] = oracle(p, s);
    ASSERT_LE(permissiveness(out.command, out.speed_scale),
              permissiveness(expected, expected_scale) + 1e-9)
        << "iteration " << iteration << ": decision " << static_cast<int>(out.command) << " "
        << out.speed_scale << ", oracle " << static_cast<int>(expected) << " " << expected_scale;
    non_run += out.command != SafetyCommand::kRun ? 1 : 0;
    non_finite_cases += (out.fail_safe_causes & kCauseNonFinite) != 0 ? 1 : 0;
  }
  // The scenes are mixed: both outcomes, and non-finite ones, occur often.
  EXPECT_GT(non_run, 300);
  EXPECT_LT(non_run, 2900);
  EXPECT_GT(non_finite_cases, 100);
}

}  // namespace
}  // namespace safetrack

namespace safetrack {
namespace {

// ---------------------------------------------------------------------------------------------
// Item 7: the intrusion distance C of ISO 13855:2010 6.3.

TEST(IntrusionDistance, Iso13855ForAHorizontalDetectionPlane) {
  EXPECT_DOUBLE_EQ(iso13855_intrusion_distance_m(0.0), 1.2);
  EXPECT_NEAR(iso13855_intrusion_distance_m(0.2), 1.12, 1e-12);
  EXPECT_NEAR(iso13855_intrusion_distance_m(0.875), 0.85, 1e-12);
  EXPECT_NEAR(iso13855_intrusion_distance_m(0.95), 0.85, 1e-12);  // not less than 850 mm
  EXPECT_NEAR(iso13855_intrusion_distance_m(3.0), 0.85, 1e-12);
  EXPECT_DOUBLE_EQ(iso13855_intrusion_distance_m(-0.1), 1.2);  // below the floor: the floor's
  EXPECT_DOUBLE_EQ(iso13855_intrusion_distance_m(std::nan("")), 1.2);
  const std::array<double, 2> heights{0.6, 0.15};
  EXPECT_NEAR(standard_intrusion_distance_m(heights), 1.14, 1e-12);  // the lowest plane's
  EXPECT_DOUBLE_EQ(standard_intrusion_distance_m({}), 1.2);
  // The decision's own default is the floor plane's, the largest (detection height unknown).
  EXPECT_DOUBLE_EQ(SafetyDecisionParams{}.intrusion_distance_m, 1.2);
}

}  // namespace
}  // namespace safetrack

namespace safetrack {
namespace {

// A track a depth camera sees over its full height gets the reach-based C; one seen by lidars
// only, or by the camera over a short span (a leg), keeps the lidar plane's C.
TEST(IntrusionDistance, DepthCameraFullViewGetsTheReachBasedC) {
  SafetyDecisionParams p;  // C = 1.2 m (no lidar height known), depth C 0.21 m
  p.plan_required = false;
  constexpr std::uint32_t kLidar = 1U << 0;
  constexpr std::uint32_t kDepth = 1U << 2;
  const double x = 0.4 + 1.9;  // S_p(0.3 m/s) with C 1.2 m: 2.11 m; with 0.21 m: 1.12 m
  const auto decide = [&](std::uint32_t mask, float min_z, float max_z) {
    SafetyDecision decision(p, test::few_tracks());
    Predictor predictor(test::few_tracks(), test_grid());
    Track t = make_track(1, x, 0.0, 0.0, 0.0, false);
    t.sensor_mask = mask;
    t.min_z_m = min_z;
    t.max_z_m = max_z;
    const std::array<GridCell, 1> cell{cell_at(x, 0.0)};
    predictor.add(t, cell);
    SafetyInput in;
    in.tracks = predictor.tracks();
    in.velocity = {0.3, 0.0, 0.0};
    in.depth_sensor_mask = kDepth;
    const SafetyOutput& out = decision.decide(in);
    EXPECT_EQ(out.obstacles.size(), 1U);
    return std::pair{out.decided_command, out.obstacles[0].intrusion_distance_m};
  };
  const auto [lidar, lidar_c] = decide(kLidar, 0.2F, 0.2F);
  EXPECT_NE(lidar, SafetyCommand::kRun);
  EXPECT_DOUBLE_EQ(lidar_c, 1.2);
  const auto [full, full_c] = decide(kLidar | kDepth, 0.1F, 1.7F);
  EXPECT_EQ(full, SafetyCommand::kRun);
  EXPECT_DOUBLE_EQ(full_c, 0.21);
  const auto [leg, leg_c] = decide(kDepth, 0.1F, 0.6F);
  EXPECT_DOUBLE_EQ(leg_c, 1.2);
  EXPECT_EQ(leg, lidar);
}

}  // namespace
}  // namespace safetrack
