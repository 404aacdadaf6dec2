#include <gtest/gtest.h>

#include <ros/message_traits.h>
#include <ros/serialization.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <numbers>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "safetrack/replay/bag_reader.hpp"
#include "safetrack/replay/replay.hpp"
#include "safetrack/replay/replay_cli.hpp"
#include "safetrack/replay/ros_messages.hpp"

namespace {

// A message whose bytes the test chooses, written under a real datatype and MD5 sum: how a
// malformed message gets into a bag.
struct RawMessage {
  std::vector<std::uint8_t> bytes;
};

}  // namespace

namespace ros::message_traits {
template <>
struct MD5Sum<RawMessage> {
  static const char* value() { return "90c7ef2dc6895d81024acba2ac42f369"; }
  static const char* value(const RawMessage&) { return value(); }
};
template <>
struct DataType<RawMessage> {
  static const char* value() { return "sensor_msgs/LaserScan"; }
  static const char* value(const RawMessage&) { return value(); }
};
template <>
struct Definition<RawMessage> {
  static const char* value() { return ""; }
  static const char* value(const RawMessage&) { return value(); }
};
}  // namespace ros::message_traits

namespace ros::serialization {
template <>
struct Serializer<RawMessage> {
  template <typename Stream>
  static void write(Stream& s, const RawMessage& m) {
    if (!m.bytes.empty()) std::memcpy(s.advance(m.bytes.size()), m.bytes.data(), m.bytes.size());
  }
  static std::uint32_t serializedLength(const RawMessage& m) {
    return static_cast<std::uint32_t>(m.bytes.size());
  }
};
}  // namespace ros::serialization

namespace {

using namespace safetrack::replay;
namespace fs = std::filesystem;

const std::string kExcerpt =
    std::string(SAFETRACK_LEG_TRACKER_TEST_DATA_DIR) + "/moving_1_excerpt.bag";
constexpr double kDeg = std::numbers::pi / 180.0;

BagTopics excerpt_topics() {
  BagTopics t;
  t.scan = "/scan";
  t.odometry = "/odom";
  t.ground_truth = "/ground_truth_people_tracks";
  return t;
}

/// The serialized bytes of every message of `topic` in the excerpt.
std::vector<std::vector<std::uint8_t>> raw_messages(const std::string& topic) {
  rosbag::Bag bag(kExcerpt, rosbag::bagmode::Read);
  rosbag::View view(bag, rosbag::TopicQuery(topic));
  std::vector<std::vector<std::uint8_t>> out;
  for (const rosbag::MessageInstance& m : view) {
    std::vector<std::uint8_t> b(m.size());
    ros::serialization::OStream s(b.data(), static_cast<std::uint32_t>(b.size()));
    m.write(s);
    out.push_back(std::move(b));
  }
  return out;
}

fs::path temp_bag(const std::string& name) {
  return fs::temp_directory_path() / (name + "-" + std::to_string(::getpid()) + ".bag");
}

// The recording's facts (shared/data/leg_tracker/README.md), read from its real bytes.
TEST(BagReader, DecodesTheRecordingsScansOdometryTfAndLabels) {
  auto bag = read_bag(kExcerpt, excerpt_topics());
  ASSERT_TRUE(bag) << bag.error();
  ASSERT_EQ(bag->scans.size(), 9U);
  EXPECT_EQ(bag->odometry.size(), 120U);
  EXPECT_EQ(bag->labels.size(), 16U);
  for (const auto& [topic, count] : bag->counts) EXPECT_EQ(count.malformed, 0U) << topic;
  const LaserScanMsg& s = bag->scans.front().msg;
  EXPECT_EQ(s.header.frame_id, "left_laser");
  EXPECT_EQ(s.ranges.size(), 768U);
  EXPECT_NEAR(s.angle_increment / kDeg, 0.3516, 1e-3);
  EXPECT_NEAR(s.angle_min / kDeg, -135.0, 0.01);
  EXPECT_NEAR((s.angle_min + 767 * s.angle_increment) / kDeg, 134.65, 0.01);
  EXPECT_NEAR(s.range_max, 11.0, 1e-3);
  // Scan header stamps run behind the record time (64 ms on this recording).
  const double lag_s = 1e-9 * static_cast<double>(bag->scans.front().record_ns - s.header.stamp_ns);
  EXPECT_GT(lag_s, 0.03);
  EXPECT_LT(lag_s, 0.1);
  // 7.5 Hz.
  const double period_s =
      1e-9 *
      static_cast<double>(bag->scans[8].msg.header.stamp_ns - bag->scans[0].msg.header.stamp_ns) /
      8.0;
  EXPECT_NEAR(period_s, 1.0 / 7.5, 0.01);
  EXPECT_EQ(bag->odometry.front().msg.child_frame_id, "/base_link");
  // Labels lie in the laser frame near a beam end point of the scan they annotate (the last one
  // recorded before them): a median 0.085 m on the whole recording.
  std::vector<double> gaps;
  std::set<std::uint32_t> ids;
  for (const BagLabel& l : bag->labels) {
    ids.insert(l.msg.id);
    const BagScan* owner = nullptr;
    for (const BagScan& sc : bag->scans) {
      if (sc.record_ns < l.record_ns) owner = &sc;
    }
    if (owner == nullptr) continue;
    double best = 1e9;
    for (std::size_t i = 0; i < owner->msg.ranges.size(); ++i) {
      const double a = owner->msg.angle_min + static_cast<double>(i) * owner->msg.angle_increment;
      const double r = owner->msg.ranges[i];
      if (!std::isfinite(r)) continue;
      best = std::min(best, std::hypot(r * std::cos(a) - l.msg.x_m, r * std::sin(a) - l.msg.y_m));
    }
    gaps.push_back(best);
  }
  ASSERT_GE(gaps.size(), 10U);
  std::sort(gaps.begin(), gaps.end());
  EXPECT_LT(gaps[gaps.size() / 2], 0.2);
  EXPECT_GE(ids.size(), 2U);
  EXPECT_LE(ids.size(), 12U);
  auto mount = lookup_mount(bag->transforms, "base_link", "left_laser");
  ASSERT_TRUE(mount) << mount.error();
  EXPECT_NEAR(mount->x_m, 0.8503, 1e-3);
  EXPECT_NEAR(mount->y_m, 0.2352, 1e-3);
  EXPECT_NEAR(mount->yaw_rad / kDeg, 42.1, 0.05);
  EXPECT_FALSE(lookup_mount(bag->transforms, "base_link", "no_such_frame"));
}

TEST(BagReader, NamesAMissingTopicAndTheTopicsTheBagHas) {
  BagTopics t = excerpt_topics();
  t.scan = "/front_scan";
  auto bag = read_bag(kExcerpt, t);
  ASSERT_FALSE(bag);
  EXPECT_NE(bag.error().find("/front_scan"), std::string::npos);
  EXPECT_NE(bag.error().find("/scan (sensor_msgs/LaserScan)"), std::string::npos);
  t = excerpt_topics();
  t.odometry = "/scan";  // a LaserScan where odometry is expected
  bag = read_bag(kExcerpt, t);
  ASSERT_FALSE(bag);
  EXPECT_NE(bag.error().find("expected nav_msgs/Odometry"), std::string::npos);
  EXPECT_FALSE(read_bag(std::string(SAFETRACK_LEG_TRACKER_TEST_DATA_DIR) + "/README.md", t));
}

// Every truncation and every corrupted length prefix of real messages is refused, never a crash
// or a huge allocation.
TEST(RosMessages, TruncatedOrCorruptedRealMessagesAreRefused) {
  const auto scans = raw_messages("/scan");
  const auto odometry = raw_messages("/odom");
  const auto tf = raw_messages("/tf");
  const auto labels = raw_messages("/ground_truth_people_tracks");
  ASSERT_FALSE(scans.empty());
  ASSERT_FALSE(odometry.empty());
  ASSERT_FALSE(tf.empty());
  ASSERT_FALSE(labels.empty());
  ASSERT_TRUE(decode_laser_scan(scans[0]));
  ASSERT_TRUE(decode_odometry(odometry[0]));
  ASSERT_TRUE(decode_tf_message(tf[0]));
  ASSERT_TRUE(decode_person(labels[0]));
  for (std::size_t n = 0; n < scans[0].size(); ++n) {
    EXPECT_FALSE(decode_laser_scan(std::span(scans[0]).first(n))) << n;
  }
  for (std::size_t n = 0; n < odometry[0].size(); ++n) {
    EXPECT_FALSE(decode_odometry(std::span(odometry[0]).first(n))) << n;
  }
  for (std::size_t n = 0; n < tf[0].size(); ++n) {
    EXPECT_FALSE(decode_tf_message(std::span(tf[0]).first(n))) << n;
  }
  for (std::size_t n = 0; n < labels[0].size(); ++n) {
    EXPECT_FALSE(decode_person(std::span(labels[0]).first(n))) << n;
  }
  // A byte too many is no message either.
  std::vector<std::uint8_t> longer = labels[0];
  longer.push_back(0);
  EXPECT_FALSE(decode_person(longer));
  // The ranges' length prefix claims 2^32 - 1 floats (after header, frame id and 7 floats).
  std::vector<std::uint8_t> huge = scans[0];
  const std::size_t frame_len = huge[12] | (huge[13] << 8);
  const std::size_t ranges_at = 16 + frame_len + 7 * 4;
  std::memset(huge.data() + ranges_at, 0xff, 4);
  EXPECT_FALSE(decode_laser_scan(huge));
  std::vector<std::uint8_t> many = tf[0];
  std::memset(many.data(), 0xff, 4);  // the transform count
  EXPECT_FALSE(decode_tf_message(many));
}

TEST(BagReader, MalformedMessagesAreCountedAndSkipped) {
  const auto scans = raw_messages("/scan");
  const fs::path file = temp_bag("malformed");
  {
    rosbag::Bag out(file.string(), rosbag::bagmode::Write);
    ros::Time t(1403024500, 0);
    RawMessage good{scans[0]};
    RawMessage truncated{std::vector<std::uint8_t>(scans[1].begin(), scans[1].begin() + 100)};
    RawMessage empty{};
    out.write("/scan", t, good);
    out.write("/scan", t + ros::Duration(0.1), truncated);
    out.write("/scan", t + ros::Duration(0.2), empty);
    out.write("/scan", t + ros::Duration(0.3), RawMessage{scans[1]});
  }
  BagTopics topics;
  topics.scan = "/scan";
  auto bag = read_bag(file, topics);
  fs::remove(file);
  ASSERT_TRUE(bag) << bag.error();
  EXPECT_EQ(bag->scans.size(), 2U);
  EXPECT_EQ(bag->counts.at("/scan").messages, 4U);
  EXPECT_EQ(bag->counts.at("/scan").malformed, 2U);
}

TEST(OdometryTimeline, InterpolatesBetweenMessagesAndHoldsAtTheEnds) {
  std::vector<BagOdometry> odo(2);
  odo[0].msg.header.stamp_ns = 1'000'000'000;
  odo[0].msg.yaw_rad = 3.0;
  odo[1].msg.header.stamp_ns = 2'000'000'000;
  odo[1].msg.x_m = 1.0;
  odo[1].msg.yaw_rad = -3.0;  // across +-pi: the short way
  const OdometryTimeline line(odo);
  EXPECT_NEAR(line.pose_at(1'500'000'000).x_m, 0.5, 1e-12);
  EXPECT_NEAR(std::abs(line.pose_at(1'500'000'000).yaw_rad), std::numbers::pi, 1e-9);
  EXPECT_NEAR(line.pose_at(0).x_m, 0.0, 1e-12);
  EXPECT_NEAR(line.pose_at(5'000'000'000).x_m, 1.0, 1e-12);
  EXPECT_NEAR(OdometryTimeline({}).pose_at(5).x_m, 0.0, 1e-12);
}

/// A synthetic bag: `n` scans of 768 beams at 7.5 Hz, a wall 3 m ahead.
BagContents synthetic_scans(int n) {
  BagContents bag;
  for (int i = 0; i < n; ++i) {
    BagScan s;
    s.msg.header.stamp_ns = 1'000'000'000 + i * 133'333'333LL;
    s.record_ns = s.msg.header.stamp_ns + 64'000'000;
    s.msg.angle_min = static_cast<float>(-135.0 * kDeg);
    s.msg.angle_increment = static_cast<float>(0.3516 * kDeg);
    s.msg.time_increment = 1.0F / 7.5F / 1024.0F;
    s.msg.scan_time = 1.0F / 7.5F;
    s.msg.range_min = 0.05F;
    s.msg.range_max = 11.0F;
    s.msg.ranges.assign(768, 3.0F);
    bag.scans.push_back(s);
  }
  return bag;
}

// The daemon's fusion loop: a cycle at each commit (stamp + the beams' duration) and one
// fallback period (1 / fusion.rate_hz) after the previous cycle while nothing comes.
TEST(ReplayFast, CyclesAtEachCommitAndAtTheFallbackRate) {
  const BagContents bag = synthetic_scans(3);
  const std::int64_t duration_ns =
      std::llround(767.0 * static_cast<double>(bag.scans[0].msg.time_increment) * 1e9);
  EXPECT_EQ(commit_time_ns(bag.scans[0].msg), bag.scans[0].msg.header.stamp_ns + duration_ns);
  ReplaySetup setup;  // fusion.rate_hz 20: a fallback cycle 50 ms after the previous one
  std::vector<std::int64_t> stamps;
  std::vector<std::int64_t> acquired;
  auto stats = replay_fast(bag, setup, [&](const safetrack::ipc::dds::TracksSample& s) {
    stamps.push_back(s.stamp_ns());
    acquired.push_back(s.latency().acquired_ns);
  });
  ASSERT_TRUE(stats) << stats.error();
  const std::int64_t c0 = commit_time_ns(bag.scans[0].msg);
  const std::int64_t c1 = commit_time_ns(bag.scans[1].msg);
  const std::int64_t c2 = commit_time_ns(bag.scans[2].msg);
  const std::vector<std::int64_t> expected{
      c0, c0 + 50'000'000, c0 + 100'000'000, c1, c1 + 50'000'000, c1 + 100'000'000, c2};
  EXPECT_EQ(stamps, expected);
  EXPECT_EQ(stats->scans, 3U);
  EXPECT_EQ(stats->cycles, 7U);
  EXPECT_EQ(stats->fallback_cycles, 4U);
  EXPECT_EQ(acquired[0], bag.scans[0].msg.header.stamp_ns);  // the batch carries beam 0's time
  EXPECT_EQ(acquired[3], bag.scans[1].msg.header.stamp_ns);
  EXPECT_GT(stats->points, 0U);
}

TEST(ReplayFast, RangesOutsideTheMessagesLimitsAreNoReturn) {
  BagContents bag = synthetic_scans(1);
  ScanConverter converter(ReplaySetup{}.preprocess, {});
  EXPECT_EQ(converter.convert(bag.scans[0].msg).size(), 768U);
  bag.scans[0].msg.ranges[0] = 12.0F;  // beyond range_max 11 m
  bag.scans[0].msg.ranges[1] = 0.01F;  // below range_min
  EXPECT_EQ(converter.convert(bag.scans[0].msg).size(), 766U);
  EXPECT_EQ(converter.counters().invalid, 2U);
}

std::string replay_excerpt() {
  ReplayOptions opt;
  opt.bag = kExcerpt;
  opt.mount_from_tf = true;
  auto loaded = load_setup(opt);
  EXPECT_TRUE(loaded) << (loaded ? "" : loaded.error());
  if (!loaded) return {};
  std::stringstream out;
  auto stats = run_fast_to(*loaded, out);
  EXPECT_TRUE(stats);
  return out.str();
}

// The same bag gives the same bytes; and the recording's people give tracks.
TEST(ReplayFast, TwoRunsGiveIdenticalOutput) {
  const std::string a = replay_excerpt();
  const std::string b = replay_excerpt();
  ASSERT_FALSE(a.empty());
  EXPECT_EQ(a, b);
  EXPECT_NE(a.find("\"state\":\"confirmed\""), std::string::npos);
  std::size_t lines = 0;
  for (char c : a) lines += c == '\n' ? 1U : 0U;
  EXPECT_EQ(lines, 25U);  // 9 scans at 7.5 Hz with two 20 Hz fallback cycles between them
}

}  // namespace
