// The real-recording rules of safetrack-eval --rosbag (recording_eval.hpp) on small synthetic
// inputs: which scan a label belongs to, the scored sector, moving a track to the frame time.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <sstream>
#include <vector>

#include "safetrack/eval/recording_eval.hpp"

namespace {

using namespace safetrack;
using namespace safetrack::eval;

constexpr std::int64_t kMs = 1'000'000;

Pose2D still(std::int64_t) {
  return {};
}

TEST(RecordingEval, ALabelBelongsToTheLastScanRecordedBeforeIt) {
  const std::vector<RecordedScan> scans{{100 * kMs, 36 * kMs}, {233 * kMs, 169 * kMs}};
  const std::vector<RecordedLabel> labels{
      {50 * kMs, 1, 1.0, 0.0},   // before every scan
      {100 * kMs, 2, 1.0, 0.0},  // at the first scan's record time: not after it
      {166 * kMs, 3, 1.0, 0.0},  // half-way: the first scan's
      {300 * kMs, 4, 1.0, 0.0},  // after the last
  };
  EXPECT_EQ(assign_labels(scans, labels), (std::vector<int>{-1, -1, 0, 1}));
}

TEST(RecordingEval, TheSectorIsMinus80To12DegreesBoundsIncluded) {
  const RecordingEvalParams p;
  const auto at = [&](double deg) {
    const double a = deg * std::numbers::pi / 180.0;
    return in_sector(2.0 * std::cos(a), 2.0 * std::sin(a), p);
  };
  EXPECT_TRUE(at(0.0));
  EXPECT_TRUE(at(-79.99));
  EXPECT_TRUE(at(11.99));
  EXPECT_FALSE(at(-80.5));
  EXPECT_FALSE(at(12.5));
  EXPECT_FALSE(at(180.0));
  EXPECT_FALSE(at(-100.0));
}

TEST(RecordingEval, ATrackIsMovedBackToTheFrameTimeAndIntoTheLaserFrame) {
  LoggedTrack t;
  t.x_m = 3.0;
  t.y_m = 0.0;
  t.vx_mps = 1.0;  // 1 m/s forward
  // 100 ms before the output: 0.1 m further back; the mount at (1, 0) facing forward.
  Pose2D p = track_in_laser_frame(t, 200 * kMs, 100 * kMs, still, {1.0, 0.0, 0.0});
  EXPECT_NEAR(p.x_m, 1.9, 1e-12);
  EXPECT_NEAR(p.y_m, 0.0, 1e-12);
  // A mount turned 90 deg to the left sees a point ahead of the robot on its right.
  p = track_in_laser_frame(t, 100 * kMs, 100 * kMs, still, {0.0, 0.0, std::numbers::pi / 2});
  EXPECT_NEAR(p.x_m, 0.0, 1e-12);
  EXPECT_NEAR(p.y_m, -3.0, 1e-12);
  // The robot drove 0.5 m forward between frame and output: at the frame time the (still)
  // object was 0.5 m further ahead of it.
  t.vx_mps = 0.0;
  const OdometryAt driving = [](std::int64_t ns) {
    return Pose2D{5.0 * 1e-9 * static_cast<double>(ns), 0.0, 0.0};  // 5 m/s
  };
  p = track_in_laser_frame(t, 200 * kMs, 100 * kMs, driving, {});
  EXPECT_NEAR(p.x_m, 3.5, 1e-9);
  // Turning: 90 deg left between frame and output; ahead at the output was left at the frame.
  const OdometryAt turning = [](std::int64_t ns) {
    return Pose2D{0.0, 0.0, ns >= 200 * kMs ? std::numbers::pi / 2 : 0.0};
  };
  p = track_in_laser_frame(t, 200 * kMs, 100 * kMs, turning, {});
  EXPECT_NEAR(p.x_m, 0.0, 1e-9);
  EXPECT_NEAR(p.y_m, 3.0, 1e-9);
}

TrackFrame frame(std::int64_t stamp, std::vector<LoggedTrack> tracks, std::int64_t acquired = 0) {
  TrackFrame f;
  f.stamp_ns = stamp;
  f.acquired_ns = acquired;
  f.tracks = std::move(tracks);
  return f;
}

LoggedTrack track(std::uint64_t id, double x, double y, bool moving = false) {
  LoggedTrack t;
  t.id = id;
  t.x_m = x;
  t.y_m = y;
  t.is_moving = moving;
  t.state = TrackState::kConfirmed;
  return t;
}

// An output after the scan's stamp that has not seen the scan yet (a fallback cycle: its newest
// batch is the previous scan, latency.acquired_ns) is passed over for the first one that has:
// the tracker's error at the scan, not the time the scan took to arrive.
TEST(RecordingEval, ScoresEachScanWithTheFirstOutputThatSawIt) {
  const std::vector<RecordedScan> scans{{164 * kMs, 100 * kMs}};
  const std::vector<RecordedLabel> labels{{230 * kMs, 7, 2.0, 0.0}};
  const std::vector<TrackFrame> frames{
      frame(110 * kMs, {track(1, 1.5, 0.0)}, 0),           // before the scan was committed
      frame(150 * kMs, {track(1, 2.05, 0.0)}, 100 * kMs),  // the scan's own cycle
  };
  RecordingEvalParams p;
  auto r = evaluate_recording(scans, labels, frames, {}, still, p);
  ASSERT_TRUE(r) << r.error();
  EXPECT_EQ(r->summary.all.matches, 1U);
  EXPECT_NEAR(r->summary.all.motp_m(), 0.5, 1e-9) << "an output that does not say is taken";
  std::vector<TrackFrame> stamped = frames;
  stamped[0].acquired_ns = 1;  // it names an older batch than the scan
  r = evaluate_recording(scans, labels, stamped, {}, still, p);
  ASSERT_TRUE(r) << r.error();
  EXPECT_EQ(r->summary.all.matches, 1U);
  EXPECT_NEAR(r->summary.all.motp_m(), 0.05, 1e-9);
}

// Three scans; labels on the first two. The first output at or after each scan's stamp is used,
// a hypothesis on the unlabelled scan is a false positive, and out-of-sector ones are not scored.
TEST(RecordingEval, ScoresEachScanWithTheFirstOutputAtOrAfterItsStamp) {
  const std::vector<RecordedScan> scans{
      {164 * kMs, 100 * kMs}, {297 * kMs, 233 * kMs}, {430 * kMs, 366 * kMs}};
  const std::vector<RecordedLabel> labels{
      {230 * kMs, 7, 2.0, 0.0},   // scan 0
      {360 * kMs, 7, 2.0, 0.0},   // scan 1
      {360 * kMs, 8, -2.0, 0.0},  // scan 1, behind the laser: not scored
  };
  const std::vector<TrackFrame> frames{
      frame(90 * kMs, {track(1, 9.0, 9.0)}),                      // before scan 0: unused
      frame(150 * kMs, {track(1, 2.1, 0.0)}),                     // scan 0: match
      frame(250 * kMs, {track(2, 2.2, 0.0, true)}),               // scan 1: match, an ID switch
      frame(400 * kMs, {track(2, 2.0, 0.0), track(3, -2.0, 0)}),  // scan 2: 1 FP, 1 out of sector
  };
  RecordingEvalParams p;
  auto r = evaluate_recording(scans, labels, frames, {}, still, p);
  ASSERT_TRUE(r) << r.error();
  EXPECT_EQ(r->frames, 3U);
  EXPECT_EQ(r->labelled_frames, 2U);
  EXPECT_EQ(r->labels_in_sector, 2U);
  EXPECT_EQ(r->summary.all.gt, 2U);
  EXPECT_EQ(r->summary.all.matches, 2U);
  EXPECT_EQ(r->summary.all.id_switches, 1U);
  EXPECT_EQ(r->summary.all.false_positives, 1U);
  EXPECT_NEAR(r->summary.all.motp_m(), 0.15, 1e-9);
  EXPECT_FALSE(r->filter_field_missing);

  // Only moving tracks: scan 1 matches, scan 0 misses, no false positive.
  p.filter = TrackFilter::kMoving;
  r = evaluate_recording(scans, labels, frames, {}, still, p);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->summary.all.matches, 1U);
  EXPECT_EQ(r->summary.all.misses, 1U);
  EXPECT_EQ(r->summary.all.false_positives, 0U);

  // No track carries dynamic_candidate: the filter says so.
  p.filter = TrackFilter::kDynamicCandidate;
  r = evaluate_recording(scans, labels, frames, {}, still, p);
  ASSERT_TRUE(r);
  EXPECT_TRUE(r->filter_field_missing);

  // Beyond the 0.75 m threshold: a miss and a false positive.
  p.filter = TrackFilter::kAll;
  p.match_distance_m = 0.05;
  r = evaluate_recording(scans, labels, frames, {}, still, p);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->summary.all.matches, 0U);
  EXPECT_EQ(r->summary.all.misses, 2U);
  EXPECT_EQ(r->summary.all.false_positives, 3U);
}

TEST(RecordingEval, TentativeTracksOnlyOnRequestAndDynamicCandidatesByTheirFlag) {
  const std::vector<RecordedScan> scans{{164 * kMs, 100 * kMs}};
  const std::vector<RecordedLabel> labels{{200 * kMs, 7, 2.0, 0.0}};
  LoggedTrack tentative = track(1, 2.0, 0.0);
  tentative.state = TrackState::kTentative;
  LoggedTrack candidate = track(2, 3.0, 0.0);
  candidate.dynamic_candidate = true;
  LoggedTrack other = track(3, 2.1, 0.0);
  other.dynamic_candidate = false;
  const std::vector<TrackFrame> frames{frame(150 * kMs, {tentative, candidate, other})};
  RecordingEvalParams p;
  auto r = evaluate_recording(scans, labels, frames, {}, still, p);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->summary.all.matches, 1U);  // track 3
  EXPECT_EQ(r->summary.all.false_positives, 1U);
  p.include_tentative = true;
  r = evaluate_recording(scans, labels, frames, {}, still, p);
  EXPECT_EQ(r->summary.all.false_positives, 2U);
  p.include_tentative = false;
  p.filter = TrackFilter::kDynamicCandidate;
  r = evaluate_recording(scans, labels, frames, {}, still, p);
  ASSERT_TRUE(r);
  EXPECT_FALSE(r->filter_field_missing);
  EXPECT_EQ(r->summary.all.matches, 0U);  // track 2 is 1 m off, beyond 0.75 m
  EXPECT_EQ(r->summary.all.false_positives, 1U);
}

}  // namespace

namespace {

TEST(RecordingEval, TheTimeMapTakesTheNearestServedScansOffset) {
  safetrack::eval::TimeMap map;
  EXPECT_EQ(map.to_bag(5), 5);  // empty: unchanged
  map.add(2'000, 1'000'000);    // bag = host + 998000
  map.add(1'000, 500'000);      // bag = host + 499000 (added out of order)
  EXPECT_EQ(map.to_bag(900), 900 + 499'000);
  EXPECT_EQ(map.to_bag(1'400), 1'400 + 499'000);
  EXPECT_EQ(map.to_bag(1'600), 1'600 + 998'000);
  EXPECT_EQ(map.to_bag(9'000), 9'000 + 998'000);
  std::istringstream ok("{\"scan\":0,\"host_ns\":10,\"bag_stamp_ns\":110}\n\n");
  auto m = safetrack::eval::read_time_map(ok);
  ASSERT_TRUE(m) << m.error();
  EXPECT_EQ(m->to_bag(20), 120);
  std::istringstream bad("{\"host_ns\":10}\n");
  EXPECT_FALSE(safetrack::eval::read_time_map(bad));
}

}  // namespace
