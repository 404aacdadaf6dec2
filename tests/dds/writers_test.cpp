// A robot reader names the writers of its robot (Reader::active_writers): several writers of one
// robot's instance are how the daemon detects an input conflict, so other robots' writers must
// not count, a deleted writer must leave at once and a silent one after the writer window. Also:
// other robots' samples never reach a robot reader, however many there are.
#include <gtest/gtest.h>

#include <chrono>
#include <initializer_list>
#include <optional>
#include <string>
#include <thread>

#include "endpoints_fixture.hpp"

namespace safetrack::ipc::dds {
namespace {

using std::chrono::milliseconds;
using test::wait_until;

class WritersTest : public test::EndpointsTest {
 protected:
  OdometryWriter writer(const std::string& robot) {
    return make_writer<OdometryTopic>(WriterOptions::for_robot(robot));
  }

  OdometryReader reader(std::chrono::nanoseconds window = std::chrono::hours(1)) {
    ReaderOptions o = for_robot(robot_);
    o.history_depth = 8;
    o.writer_window = window;
    return make_reader<OdometryTopic>(o);
  }

  /// Writes a sample with every writer, then takes with every reader, until `done` (5 s at most).
  template <typename Done, typename... Writers>
  bool write_until(std::initializer_list<OdometryReader*> readers, Done done, Writers&... writers) {
    OdometryData out;
    return wait_until([&] {
      ++sample_.stamp_ns;
      (..., (void)writers.write(sample_));
      for (OdometryReader* r : readers) (void)r->try_take_latest(out);
      return done();
    });
  }

  /// write_until `r` counts `n` writers.
  template <typename... Writers>
  bool written_until(OdometryReader& r, std::uint32_t n, Writers&... writers) {
    return write_until(
        {&r}, [&] { return r.active_writers().count == n; }, writers...);
  }

  OdometryData sample_;
};

// Two writers of this robot are two active writers, with distinct handles and GUIDs.
TEST_F(WritersTest, TwoWritersOfOneRobotAreBothNamed) {
  auto r = reader();
  auto a = writer(robot_);
  auto b = writer(robot_);
  ASSERT_TRUE(written_until(r, 2, a, b));
  const ActiveWriters w = r.active_writers();
  EXPECT_NE(w.writers[0].handle, w.writers[1].handle);
  EXPECT_NE(w.writers[0].guid, w.writers[1].guid);
  EXPECT_NE(w.writers[0].guid, Guid{});
  EXPECT_NE(w.writers[0].last_sample_ns, 0);
}

// Writers of other robots' instances are no conflict: only this robot's writer counts, and none
// of their samples reaches this reader.
TEST_F(WritersTest, WritersOfOtherRobotsAreNotCounted) {
  auto r = reader();
  auto mine = writer(robot_);
  auto theirs = writer(robot_ + "-other");
  auto third = writer(robot_ + "-third");
  ASSERT_TRUE(written_until(r, 1, mine, theirs, third));
  OdometryData d;
  OdometryData out;
  for (int i = 0; i < 200; ++i) {
    d.stamp_ns = 1000 + i;
    ASSERT_TRUE(theirs.write(d));
    ASSERT_TRUE(third.write(d));
    const auto got = r.try_take_latest(out);
    ASSERT_TRUE(got);
    if (*got == TakeResult::kNewData) {
      EXPECT_EQ(out.robot_id.view(), robot_);
    }
  }
  EXPECT_EQ(r.active_writers().count, 1U);
}

// A writer that is deleted is forgotten at once (the window is an hour here).
TEST_F(WritersTest, DeletedWriterLeavesAtOnce) {
  auto r = reader();
  auto a = writer(robot_);
  std::optional<OdometryWriter> b(writer(robot_));
  ASSERT_TRUE(written_until(r, 2, a, *b));
  b.reset();
  EXPECT_TRUE(wait_until([&] { return r.active_writers().count == 1; }));
}

// A writer that stays matched but stops writing leaves once the window has passed; within the
// window it still counts.
TEST_F(WritersTest, SilentWriterLeavesAfterTheWindow) {
  auto long_window = reader();
  auto short_window = reader(milliseconds(300));
  auto a = writer(robot_);
  auto b = writer(robot_);
  const auto count = [](OdometryReader& r) { return r.active_writers().count; };
  ASSERT_TRUE(write_until(
      {&long_window, &short_window},
      [&] { return count(long_window) == 2 && count(short_window) == 2; }, a, b));
  // Only `a` writes from now on.
  EXPECT_TRUE(write_until(
      {&long_window, &short_window}, [&] { return count(short_window) == 1; }, a));
  EXPECT_EQ(long_window.active_writers().count, 2U);
}

// A reader of every robot names no writers: several robots' writers are no conflict there.
TEST_F(WritersTest, ReaderOfEveryRobotNamesNone) {
  ReaderOptions o;
  auto r = OdometryReader::create(*context_, o);
  ASSERT_TRUE(r) << r.error().message;
  auto a = writer(robot_);
  OdometryData out;
  ASSERT_TRUE(write_until(
      {},
      [&] {
        auto got = r->try_take_latest(out);
        return got && *got == TakeResult::kNewData;
      },
      a));
  EXPECT_EQ(r->active_writers().count, 0U);
}

TEST_F(WritersTest, RejectsANonPositiveWindow) {
  ReaderOptions o = ReaderOptions::for_robot(robot_);
  o.writer_window = std::chrono::nanoseconds(0);
  auto r = OdometryReader::create(*context_, o);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, DdsErrc::kInvalidArgument);
}

TEST(GuidText, FourBigEndianWords) {
  Guid g{};
  for (std::size_t i = 0; i < g.size(); ++i) g[i] = static_cast<std::uint8_t>(i * 17);
  EXPECT_EQ(guid_text(g), "00112233:44556677:8899aabb:ccddeeff");
}

}  // namespace
}  // namespace safetrack::ipc::dds
