// CLEAR-MOT (tools/eval/clear_mot.hpp) on tiny hand-computed cases: each TEST builds a few frames
// whose metrics can be counted by hand, and checks them.
#include "safetrack/eval/clear_mot.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace safetrack::eval {
namespace {

GtObject object(std::uint32_t id, double x, double y, ObjectClass cls = ObjectClass::kDynamic) {
  GtObject g;
  g.id = id;
  g.cls = cls;
  g.x_m = x;
  g.y_m = y;
  return g;
}

Hypothesis track(std::uint64_t id, double x, double y, bool moving = true) {
  return Hypothesis{id, x, y, moving};
}

MotParams centre_gate() {
  MotParams p;
  p.gate = Gate::kCentre;
  return p;
}

// One object, tracked in frames 1 and 2 and not in frame 3: one miss, no fragmentation (the run
// is not resumed), MOTA = 1 - 1/3.
TEST(ClearMot, OneMiss) {
  MotAccumulator acc(centre_gate());
  const std::vector<GtObject> gt{object(1, 2.0, 0.0)};
  acc.add_frame(gt, std::vector<Hypothesis>{track(7, 2.0, 0.0)});
  acc.add_frame(gt, std::vector<Hypothesis>{track(7, 2.0, 0.0)});
  acc.add_frame(gt, {});
  const MotRow r = acc.summary().all;
  EXPECT_EQ(r.gt, 3U);
  EXPECT_EQ(r.matches, 2U);
  EXPECT_EQ(r.misses, 1U);
  EXPECT_EQ(r.false_positives, 0U);
  EXPECT_EQ(r.id_switches, 0U);
  EXPECT_EQ(r.fragmentations, 0U);
  EXPECT_NEAR(r.mota(), 1.0 - 1.0 / 3.0, 1e-12);
}

// A track far from every object in one frame is one false positive (a phantom), in the row of
// the class its motion claims.
TEST(ClearMot, OneFalsePositive) {
  MotAccumulator acc(centre_gate());
  const std::vector<GtObject> gt{object(1, 2.0, 0.0)};
  acc.add_frame(gt, std::vector<Hypothesis>{track(7, 2.0, 0.0)});
  acc.add_frame(gt, std::vector<Hypothesis>{track(7, 2.0, 0.0), track(8, -3.0, 1.0, false)});
  acc.add_frame(gt, std::vector<Hypothesis>{track(7, 2.0, 0.0)});
  const MotSummary s = acc.summary();
  EXPECT_EQ(s.all.false_positives, 1U);
  EXPECT_EQ(s.all.false_positives_on_objects, 0U);
  EXPECT_EQ(s.statics.false_positives, 1U);  // not moving: a static phantom
  EXPECT_EQ(s.dynamic.false_positives, 0U);
  EXPECT_EQ(s.all.misses, 0U);
  EXPECT_NEAR(s.all.mota(), 1.0 - 1.0 / 3.0, 1e-12);
}

// The object's track changes from id 7 to id 9 between frames 2 and 3: one ID switch, no miss,
// no fragmentation.
TEST(ClearMot, OneIdSwitch) {
  MotAccumulator acc(centre_gate());
  const std::vector<GtObject> gt{object(1, 2.0, 0.0)};
  acc.add_frame(gt, std::vector<Hypothesis>{track(7, 2.0, 0.0)});
  acc.add_frame(gt, std::vector<Hypothesis>{track(7, 2.1, 0.0)});
  acc.add_frame(gt, std::vector<Hypothesis>{track(9, 2.0, 0.1)});
  acc.add_frame(gt, std::vector<Hypothesis>{track(9, 2.0, 0.0)});
  const MotRow r = acc.summary().all;
  EXPECT_EQ(r.id_switches, 1U);
  EXPECT_EQ(r.misses, 0U);
  EXPECT_EQ(r.fragmentations, 0U);
  EXPECT_NEAR(r.mota(), 1.0 - 1.0 / 4.0, 1e-12);
}

// Tracked in frames 1-2, lost in frame 3, tracked again (same id) in frame 4: one
// fragmentation, one miss, no ID switch.
TEST(ClearMot, OneFragmentation) {
  MotAccumulator acc(centre_gate());
  const std::vector<GtObject> gt{object(1, 2.0, 0.0)};
  acc.add_frame(gt, std::vector<Hypothesis>{track(7, 2.0, 0.0)});
  acc.add_frame(gt, std::vector<Hypothesis>{track(7, 2.0, 0.0)});
  acc.add_frame(gt, {});
  acc.add_frame(gt, std::vector<Hypothesis>{track(7, 2.0, 0.0)});
  const MotRow r = acc.summary().all;
  EXPECT_EQ(r.fragmentations, 1U);
  EXPECT_EQ(r.misses, 1U);
  EXPECT_EQ(r.id_switches, 0U);
}

// MOTP is the mean centre distance of the matches: 0.1, 0.2 and 0.3 m give 0.2 m.
TEST(ClearMot, MotpIsTheMeanMatchDistance) {
  MotAccumulator acc(centre_gate());
  const std::vector<GtObject> gt{object(1, 2.0, 0.0)};
  acc.add_frame(gt, std::vector<Hypothesis>{track(7, 2.1, 0.0)});
  acc.add_frame(gt, std::vector<Hypothesis>{track(7, 2.0, -0.2)});
  acc.add_frame(gt, std::vector<Hypothesis>{track(7, 1.7, 0.0)});
  EXPECT_NEAR(acc.summary().all.motp_m(), 0.2, 1e-12);
}

// Beyond the match distance there is no match: a miss and a false positive. The gate is
// configurable.
TEST(ClearMot, MatchDistanceGates) {
  const std::vector<GtObject> gt{object(1, 2.0, 0.0)};
  const std::vector<Hypothesis> hyps{track(7, 2.6, 0.0)};
  MotAccumulator strict(centre_gate());
  strict.add_frame(gt, hyps);
  EXPECT_EQ(strict.summary().all.misses, 1U);
  EXPECT_EQ(strict.summary().all.false_positives, 1U);
  MotParams wide = centre_gate();
  wide.match_distance_m = 0.7;
  MotAccumulator lenient(wide);
  lenient.add_frame(gt, hyps);
  EXPECT_EQ(lenient.summary().all.matches, 1U);
}

// The footprint gate measures to the object's shape: a track on the end of a 4 m wall matches
// the wall (its centre is 1.8 m away); MOTP still reports the centre distance.
TEST(ClearMot, FootprintGateMatchesAnyPartOfALongObject) {
  GtObject wall = object(102, 0.0, -5.0, ObjectClass::kStatic);
  sim::Shape box;
  box.kind = sim::Shape::Kind::kBox;
  box.cx_m = 0.0;
  box.cy_m = -5.0;
  box.half_x_m = 2.0;
  box.half_y_m = 0.05;
  wall.footprint.push_back(box);
  const std::vector<GtObject> gt{wall};
  const std::vector<Hypothesis> hyps{track(3, 1.8, -4.9, false)};
  MotAccumulator footprint(MotParams{});  // the default gate
  footprint.add_frame(gt, hyps);
  EXPECT_EQ(footprint.summary().statics.matches, 1U);
  EXPECT_NEAR(footprint.summary().statics.motp_m(), std::hypot(1.8, 0.1), 1e-12);
  MotAccumulator centre(centre_gate());
  centre.add_frame(gt, hyps);
  EXPECT_EQ(centre.summary().statics.matches, 0U);
  EXPECT_NEAR(distance_to_footprint(wall.footprint, 2.3, -5.0), 0.3, 1e-12);
  EXPECT_NEAR(distance_to_footprint(wall.footprint, 1.0, -5.0), 0.0, 1e-12);
}

// Bernardin & Stiefelhagen's first step: a correspondence that is still within the gate is kept
// even when swapping would be cheaper, so two close objects do not swap ids.
TEST(ClearMot, ValidCorrespondencesAreKept) {
  MotAccumulator acc(centre_gate());
  acc.add_frame(std::vector<GtObject>{object(1, 0.0, 0.0), object(2, 1.0, 0.0)},
                std::vector<Hypothesis>{track(10, 0.0, 0.0), track(20, 1.0, 0.0)});
  // Now track 10 is nearer object 2 and track 20 nearer object 1, both still within 0.5 m.
  acc.add_frame(std::vector<GtObject>{object(1, 0.4, 0.0), object(2, 0.6, 0.0)},
                std::vector<Hypothesis>{track(10, 0.7, 0.0), track(20, 0.3, 0.0)});
  const MotRow r = acc.summary().all;
  EXPECT_EQ(r.matches, 4U);
  EXPECT_EQ(r.id_switches, 0U);
  EXPECT_NEAR(r.motp_m(), (0.0 + 0.0 + 0.3 + 0.3) / 4.0, 1e-12);
}

// Hungarian matching finds the assignment with the most matches; greedy (nearest pair first) can
// take a pair that leaves another object unmatched.
TEST(ClearMot, HungarianMatchesMoreThanGreedy) {
  const std::vector<GtObject> gt{object(1, 0.0, 0.0), object(2, 0.8, 0.0)};
  const std::vector<Hypothesis> hyps{track(10, 0.38, 0.0), track(11, -0.45, 0.0)};
  MotAccumulator hungarian(centre_gate());
  hungarian.add_frame(gt, hyps);
  EXPECT_EQ(hungarian.summary().all.matches, 2U);
  MotParams g = centre_gate();
  g.matching = Matching::kGreedy;
  MotAccumulator greedy(g);
  greedy.add_frame(gt, hyps);
  EXPECT_EQ(greedy.summary().all.matches, 1U);
  EXPECT_EQ(greedy.summary().all.misses, 1U);
}

// A don't-care object (hidden from every sensor) with a track on it: no match, no false
// positive, no miss; without a track: no miss either.
TEST(ClearMot, DontCareObjectsCountNothing) {
  MotAccumulator acc(centre_gate());
  GtObject hidden = object(1, 2.0, 0.0);
  hidden.evaluated = false;
  acc.add_frame(std::vector<GtObject>{hidden}, std::vector<Hypothesis>{track(7, 2.0, 0.0)});
  acc.add_frame(std::vector<GtObject>{hidden}, {});
  const MotSummary s = acc.summary();
  EXPECT_EQ(s.all.gt, 0U);
  EXPECT_EQ(s.all.false_positives, 0U);
  EXPECT_EQ(s.all.misses, 0U);
  EXPECT_EQ(s.dont_care_matches, 1U);
}

// A second track on an object already matched is a false positive "on an object", in that
// object's row (a table's second leg is a static duplicate, whatever the track claims).
TEST(ClearMot, DuplicateTrackIsAFalsePositiveOnTheObject) {
  MotAccumulator acc(centre_gate());
  const std::vector<GtObject> gt{object(100, 3.0, 0.0, ObjectClass::kStatic)};
  acc.add_frame(gt, std::vector<Hypothesis>{track(1, 3.0, 0.0, false), track(2, 3.3, 0.0, true)});
  const MotSummary s = acc.summary();
  EXPECT_EQ(s.statics.matches, 1U);
  EXPECT_EQ(s.statics.false_positives, 1U);
  EXPECT_EQ(s.statics.false_positives_on_objects, 1U);
  EXPECT_EQ(s.dynamic.false_positives, 0U);
}

// A static object reported moving (by its track or a duplicate on it) is counted per frame, with
// the longest run of consecutive frames: moving in frames 2, 3 and 6 gives 3 frames, run 2.
TEST(ClearMot, StaticObjectMovingRuns) {
  MotAccumulator acc(centre_gate());
  const std::vector<GtObject> gt{object(100, 3.0, 0.0, ObjectClass::kStatic)};
  for (const bool moving : {false, true, true, false, false}) {
    acc.add_frame(gt, std::vector<Hypothesis>{track(1, 3.0, 0.0, moving)});
  }
  // Frame 6: the track is still, but a moving duplicate sits on the object.
  acc.add_frame(gt, std::vector<Hypothesis>{track(1, 3.0, 0.0, false), track(2, 3.2, 0.0, true)});
  const MotSummary s = acc.summary();
  EXPECT_EQ(s.static_moving_frames, 3U);
  EXPECT_EQ(s.static_longest_moving_run, 2U);
  EXPECT_EQ(s.static_longest_run_object, 100U);
}

// Mostly tracked / mostly lost: an object matched in 4 of 5 frames is MT, one matched in 0 of 5
// is ML.
TEST(ClearMot, MostlyTrackedAndMostlyLost) {
  MotAccumulator acc(centre_gate());
  for (int k = 0; k < 5; ++k) {
    const std::vector<GtObject> gt{object(1, 2.0, 0.0), object(2, -2.0, 0.0)};
    std::vector<Hypothesis> hyps;
    if (k != 2) hyps.push_back(track(7, 2.0, 0.0));
    acc.add_frame(gt, hyps);
  }
  const MotRow r = acc.summary().dynamic;
  EXPECT_EQ(r.objects, 2U);
  EXPECT_EQ(r.mostly_tracked, 1U);
  EXPECT_EQ(r.mostly_lost, 1U);
}

// The assignment is optimal, forbidden pairs (cost < 0) are never used, and rectangular
// problems work both ways round.
TEST(Hungarian, OptimalAndRespectsForbiddenPairs) {
  // Rows x cols = 3 x 3; the optimum is (0,1) + (1,0) + (2,2) = 1 + 2 + 2 = 5.
  const std::vector<double> cost{4, 1, 3, 2, 0, 5, 3, 2, 2};
  const std::vector<int> a = hungarian_assignment(cost, 3, 3);
  EXPECT_EQ(cost[0 * 3 + static_cast<std::size_t>(a[0])] +
                cost[1 * 3 + static_cast<std::size_t>(a[1])] +
                cost[2 * 3 + static_cast<std::size_t>(a[2])],
            5.0);
  // Forbidden pairs: row 0 may only take column 1, row 1 nothing.
  const std::vector<double> f{-1, 0.3, -1, -1, -1, -1};
  const std::vector<int> b = hungarian_assignment(f, 2, 3);
  EXPECT_EQ(b[0], 1);
  EXPECT_EQ(b[1], -1);
  // 3 rows, 1 column: the cheapest row gets it.
  const std::vector<double> g{0.4, 0.1, 0.3};
  const std::vector<int> c = hungarian_assignment(g, 3, 1);
  EXPECT_EQ(c, (std::vector<int>{-1, 0, -1}));
}

}  // namespace
}  // namespace safetrack::eval
