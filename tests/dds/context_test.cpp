// DdsContext creation and its error reporting.
#include "safetrack/ipc/dds/context.hpp"

#include <gtest/gtest.h>

#include "dds_test_support.hpp"

namespace safetrack::ipc::dds {
namespace {

// Confirms a context can be created on the loopback configuration and reports its domain.
TEST(DdsContextTest, CreatesParticipant) {
  test::use_loopback_config();
  auto ctx = DdsContext::create(DdsContextOptions::for_domain(test::test_domain_id()));
  ASSERT_TRUE(ctx) << ctx.error().message;
  EXPECT_GT(ctx->participant(), 0);
  EXPECT_EQ(ctx->domain_id(), test::test_domain_id());
  DdsContext moved = std::move(*ctx);
  EXPECT_GT(moved.participant(), 0);
  EXPECT_EQ(ctx->participant(), 0);
}

// Confirms a configuration naming a missing network interface fails with an error that says
// what to check (CYCLONEDDS_URI, the interface).
TEST(DdsContextTest, MissingInterfaceGivesActionableError) {
  const std::uint32_t domain = test::test_domain_id() + 1;  // a domain nobody else created here
  auto ctx = DdsContext::create(
      {.domain_id = domain,
       .config = "<CycloneDDS><Domain><General><Interfaces><NetworkInterface "
                 "name=\"safetrack-no-such-if0\"/></Interfaces></General></Domain></CycloneDDS>"});
  ASSERT_FALSE(ctx);
  EXPECT_EQ(ctx.error().code, DdsErrc::kDomainCreate);
  EXPECT_LT(ctx.error().dds_retcode, 0);
  EXPECT_NE(ctx.error().message.find("network interface"), std::string::npos);
  EXPECT_NE(ctx.error().message.find("CYCLONEDDS_URI"), std::string::npos);
  EXPECT_NE(ctx.error().message.find(std::to_string(domain)), std::string::npos);
}

// Confirms an explicit configuration is accepted once per domain and refused the second time.
TEST(DdsContextTest, ExplicitConfigOnlyOncePerDomain) {
  const std::uint32_t domain = test::test_domain_id() + 2;
  const std::string config = "file://" SAFETRACK_DDS_LOOPBACK_CONFIG;
  auto first = DdsContext::create({.domain_id = domain, .config = config});
  ASSERT_TRUE(first) << first.error().message;
  auto second = DdsContext::create({.domain_id = domain, .config = config});
  ASSERT_FALSE(second);
  EXPECT_EQ(second.error().code, DdsErrc::kInvalidArgument);
  auto plain = DdsContext::create({.domain_id = domain, .config = {}});
  EXPECT_TRUE(plain) << plain.error().message;
}

}  // namespace
}  // namespace safetrack::ipc::dds
