#pragma once
// The fixture of the in-process endpoint tests: a context in this process's domain on the
// loopback configuration, a robot id of the running test, and helpers to create endpoints and
// wait for samples.
#include <gtest/gtest.h>

#include <optional>
#include <string>

#include "dds_test_support.hpp"
#include "safetrack/ipc/dds/context.hpp"
#include "safetrack/ipc/dds/endpoints.hpp"

namespace safetrack::ipc::dds::test {

class EndpointsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    use_loopback_config();
    auto ctx = DdsContext::create(DdsContextOptions::for_domain(test_domain_id()));
    ASSERT_TRUE(ctx) << ctx.error().message;
    context_.emplace(std::move(*ctx));
    robot_ = unique_robot_id(::testing::UnitTest::GetInstance()->current_test_info()->name());
  }

  template <typename Topic>
  Writer<Topic> make_writer(WriterOptions options = {}) {
    if (options.robot_id.empty()) {
      options.robot_id = robot_;
    }
    auto w = Writer<Topic>::create(*context_, options);
    EXPECT_TRUE(w) << w.error().message;
    return std::move(*w);
  }

  template <typename Topic>
  Reader<Topic> make_reader(ReaderOptions options = {}) {
    auto r = Reader<Topic>::create(*context_, options);
    EXPECT_TRUE(r) << r.error().message;
    return std::move(*r);
  }

  static ReaderOptions for_robot(const std::string& robot) {
    return ReaderOptions::for_robot(robot);
  }

  /// Polls try_take_latest until a sample arrives (at most 5 s).
  template <typename Topic>
  bool receive(Reader<Topic>& reader, typename Topic::Sample& out) {
    return wait_until([&] {
      auto r = reader.try_take_latest(out);
      EXPECT_TRUE(r) << r.error().message;
      return r && *r == TakeResult::kNewData;
    });
  }

  template <typename Topic>
  void expect_matched(Reader<Topic>& reader) {
    ASSERT_TRUE(wait_until([&] {
      auto s = reader.status();
      return s && s->matched_writers > 0;
    }));
  }

  std::optional<DdsContext> context_;
  std::string robot_;
};

}  // namespace safetrack::ipc::dds::test
