// Tests of the logging set-up decisions and of the fault rate limiter, with injected times.
#include "safetrack/daemon/logging.hpp"

#include <gtest/gtest.h>
#include <spdlog/sinks/ostream_sink.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <cstdlib>
#include <sstream>

namespace safetrack::daemon {
namespace {

using namespace std::chrono_literals;

constexpr MonoTimeNs kS = 1'000'000'000;
constexpr MonoTimeNs kT0 = 100 * kS;

// Confirms "auto" follows whether systemd started us; explicit sinks are kept.
TEST(LogSinkChoice, AutoFollowsSystemd) {
  EXPECT_EQ(resolve_sink(LogSink::kAuto, true), LogSink::kJournal);
  EXPECT_EQ(resolve_sink(LogSink::kAuto, false), LogSink::kConsole);
  EXPECT_EQ(resolve_sink(LogSink::kConsole, true), LogSink::kConsole);
  EXPECT_EQ(resolve_sink(LogSink::kJournal, false), LogSink::kJournal);
}

// Confirms systemd is detected by INVOCATION_ID or JOURNAL_STREAM.
TEST(LogSinkChoice, DetectsSystemdFromEnvironment) {
  unsetenv("INVOCATION_ID");
  unsetenv("JOURNAL_STREAM");
  EXPECT_FALSE(started_by_systemd());
  setenv("JOURNAL_STREAM", "8:12345", 1);
  EXPECT_TRUE(started_by_systemd());
  unsetenv("JOURNAL_STREAM");
  setenv("INVOCATION_ID", "0123456789abcdef", 1);
  EXPECT_TRUE(started_by_systemd());
  unsetenv("INVOCATION_ID");
}

// Confirms the first occurrence passes, repeats within the interval are held back and counted,
// and the first one after the interval passes with the count.
TEST(RateLimiter, FirstThenOncePerIntervalWithCount) {
  RateLimiter limiter(10s);
  EXPECT_TRUE(limiter.occur("front/malformed", kT0).emit);
  for (int i = 1; i <= 37; ++i) {
    EXPECT_FALSE(limiter.occur("front/malformed", kT0 + i * (kS / 10)).emit);
  }
  const RateLimiter::Decision d = limiter.occur("front/malformed", kT0 + 10 * kS);
  EXPECT_TRUE(d.emit);
  EXPECT_EQ(d.suppressed, 37U);
  // The count restarts after a report.
  EXPECT_FALSE(limiter.occur("front/malformed", kT0 + 11 * kS).emit);
  const RateLimiter::Decision next = limiter.occur("front/malformed", kT0 + 20 * kS);
  EXPECT_TRUE(next.emit);
  EXPECT_EQ(next.suppressed, 1U);
}

// Confirms fault kinds are limited independently.
TEST(RateLimiter, KeysAreIndependent) {
  RateLimiter limiter(10s);
  EXPECT_TRUE(limiter.occur("front/malformed", kT0).emit);
  EXPECT_TRUE(limiter.occur("rear/malformed", kT0 + 1).emit);
  EXPECT_FALSE(limiter.occur("front/malformed", kT0 + 2).emit);
  EXPECT_TRUE(limiter.occur("front/timeout", kT0 + 3).emit);
}

// Confirms held-back counts of a fault that went quiet are handed out once the interval passed.
TEST(RateLimiter, QuietFaultsAreFlushed) {
  RateLimiter limiter(10s);
  limiter.occur("a", kT0);
  limiter.occur("a", kT0 + kS);
  limiter.occur("a", kT0 + 2 * kS);
  limiter.occur("b", kT0);                              // no held-back occurrences
  EXPECT_TRUE(limiter.take_due(kT0 + 5 * kS).empty());  // interval not over yet
  const auto due = limiter.take_due(kT0 + 10 * kS);
  ASSERT_EQ(due.size(), 1U);
  EXPECT_EQ(due[0].key, "a");
  EXPECT_EQ(due[0].suppressed, 2U);
  EXPECT_TRUE(limiter.take_due(kT0 + 30 * kS).empty());  // already reported
}

class RateLimitedLogTest : public ::testing::Test {
 protected:
  RateLimitedLogTest()
      : sink_(std::make_shared<spdlog::sinks::ostream_sink_mt>(out_)),
        logger_(std::make_shared<spdlog::logger>("test", sink_)) {
    sink_->set_pattern("%l|%v");
  }
  std::ostringstream out_;
  std::shared_ptr<spdlog::sinks::ostream_sink_mt> sink_;
  std::shared_ptr<spdlog::logger> logger_;
};

// Confirms the lines written: the first, then one per interval naming the held-back count.
TEST_F(RateLimitedLogTest, WritesFirstAndCountedRepeats) {
  RateLimitedLog log(logger_, 10s);
  const std::string msg = "sensor front_left: malformed telegram";
  EXPECT_TRUE(log.log(spdlog::level::warn, "front_left/malformed", msg, kT0));
  for (int i = 1; i <= 37; ++i) {
    EXPECT_FALSE(log.log(spdlog::level::warn, "front_left/malformed", msg, kT0 + i * kS / 10));
  }
  EXPECT_TRUE(log.log(spdlog::level::warn, "front_left/malformed", msg, kT0 + 10 * kS));
  EXPECT_EQ(out_.str(),
            "warning|sensor front_left: malformed telegram\n"
            "warning|sensor front_left: malformed telegram (x37 since last report)\n");
}

// Confirms flush() reports the count of a fault that stopped, with its last message.
TEST_F(RateLimitedLogTest, FlushReportsQuietFault) {
  RateLimitedLog log(logger_, 10s);
  log.log(spdlog::level::err, "rear/timeout", "sensor rear: timeout", kT0);
  log.log(spdlog::level::err, "rear/timeout", "sensor rear: timeout", kT0 + kS);
  log.flush(kT0 + 5 * kS);
  log.flush(kT0 + 11 * kS);
  log.flush(kT0 + 30 * kS);
  EXPECT_EQ(out_.str(),
            "error|sensor rear: timeout\n"
            "error|sensor rear: timeout (x1 since last report)\n");
}

// Confirms the start-up report logs the effective configuration and the assumptions.
TEST_F(RateLimitedLogTest, EffectiveConfigIsLogged) {
  Config c;
  c.sensors.resize(1);
  c.sensors[0].name = "front";
  c.simulation = SimulationConfig{};
  log_effective_config(*logger_, c, "/etc/safetrack/safetrack.yaml");
  const std::string text = out_.str();
  EXPECT_NE(text.find("info|effective configuration (from /etc/safetrack/safetrack.yaml):"),
            std::string::npos);
  EXPECT_NE(text.find("info|  robot_id: \"demo\""), std::string::npos) << text;
  EXPECT_NE(text.find("info|assumption: plan disabled: current velocity assumed held"),
            std::string::npos);
}

// Confirms the configured level reaches spdlog.
TEST(SetupLogging, ConsoleLoggerHasConfiguredLevel) {
  LoggingConfig config;
  config.level = LogLevel::kWarn;
  config.sink = LogSink::kConsole;
  const auto logger = setup_logging(config, "setup_test");
  EXPECT_EQ(logger->level(), spdlog::level::warn);
  EXPECT_EQ(spdlog::default_logger().get(), logger.get());
}

}  // namespace
}  // namespace safetrack::daemon
