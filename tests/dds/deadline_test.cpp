// Deadline supervision: a reader with a requested deadline counts misses once its writer stops,
// per robot, and not while samples keep coming.
#include <gtest/gtest.h>

#include <chrono>
#include <optional>
#include <string>
#include <thread>

#include "dds_test_support.hpp"
#include "safetrack/ipc/dds/context.hpp"
#include "safetrack/ipc/dds/endpoints.hpp"

namespace safetrack::ipc::dds {
namespace {

using std::chrono::milliseconds;

class DeadlineTest : public ::testing::Test {
 protected:
  void SetUp() override {
    test::use_loopback_config();
    auto ctx = DdsContext::create(DdsContextOptions::for_domain(test::test_domain_id()));
    ASSERT_TRUE(ctx) << ctx.error().message;
    context_.emplace(std::move(*ctx));
  }

  std::optional<DdsContext> context_;
};

constexpr milliseconds kDeadline{100};

// Confirms the missed-deadline count stays 0 while the writer publishes faster than the
// deadline, and rises once it stops, on both the reader and the writer side.
TEST_F(DeadlineTest, ReaderCountsMissedDeadlinesAfterWriterStops) {
  const std::string robot = test::unique_robot_id("deadline");
  auto writer =
      OdometryWriter::create(*context_, {.robot_id = robot, .deadline = kDeadline, .lifespan = {}});
  ASSERT_TRUE(writer) << writer.error().message;
  ReaderOptions ro;
  ro.robot_id = robot;
  ro.deadline = kDeadline;
  auto reader = OdometryReader::create(*context_, ro);
  ASSERT_TRUE(reader) << reader.error().message;
  ASSERT_TRUE(test::wait_until([&] {
    auto s = reader->status();
    return s && s->matched_writers == 1;
  }));

  OdometryData d;
  OdometryData out;
  for (int i = 0; i < 30; ++i) {  // 300 ms at 100 Hz
    d.stamp_ns = i;
    ASSERT_TRUE(writer->write(d));
    (void)reader->try_take_latest(out);
    std::this_thread::sleep_for(milliseconds(10));
  }
  auto while_alive = reader->missed_deadlines();
  ASSERT_TRUE(while_alive) << while_alive.error().message;
  EXPECT_EQ(*while_alive, 0U);

  // The writer stops: within a few deadline periods the reader must notice.
  ASSERT_TRUE(test::wait_until(
      [&] {
        auto m = reader->missed_deadlines();
        return m && *m >= 2;
      },
      milliseconds(2000)));
  auto offered = writer->missed_deadlines();
  ASSERT_TRUE(offered);
  EXPECT_GE(*offered, 1U);

  // Writing again resumes without further misses being required to clear anything.
  ASSERT_TRUE(writer->write(d));
  auto r = reader->try_take_latest(out);
  ASSERT_TRUE(r);
}

// Confirms deadlines are supervised per robot: another robot going silent on the same topic
// does not count against this robot's filtered reader.
TEST_F(DeadlineTest, OtherRobotsGoingSilentDoNotCount) {
  const std::string mine = test::unique_robot_id("mine");
  const std::string other = test::unique_robot_id("other");
  auto my_writer =
      OdometryWriter::create(*context_, {.robot_id = mine, .deadline = kDeadline, .lifespan = {}});
  auto other_writer =
      OdometryWriter::create(*context_, {.robot_id = other, .deadline = kDeadline, .lifespan = {}});
  ASSERT_TRUE(my_writer && other_writer);
  ReaderOptions ro;
  ro.robot_id = mine;
  ro.deadline = kDeadline;
  auto reader = OdometryReader::create(*context_, ro);
  ASSERT_TRUE(reader) << reader.error().message;
  ASSERT_TRUE(test::wait_until([&] {
    auto s = reader->status();
    return s && s->matched_writers == 2;
  }));

  OdometryData d;
  ASSERT_TRUE(other_writer->write(d));  // one sample, then silence
  for (int i = 0; i < 40; ++i) {        // 400 ms: four deadline periods
    ASSERT_TRUE(my_writer->write(d));
    std::this_thread::sleep_for(milliseconds(10));
  }
  auto missed = reader->missed_deadlines();
  ASSERT_TRUE(missed);
  EXPECT_EQ(*missed, 0U);
}

}  // namespace
}  // namespace safetrack::ipc::dds
