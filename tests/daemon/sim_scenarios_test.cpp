// Confirms the config's Scenario names are exactly the simulator's (SimWorld::scenario_names(),
// the list the simulator accepts), so neither can grow without the other.
#include <gtest/gtest.h>

#include <string_view>
#include <vector>

#include "safetrack/daemon/config.hpp"
#include "safetrack/drivers/sim/sim_world.hpp"

namespace safetrack::daemon {
namespace {

TEST(SimScenarios, ConfigEnumMatchesSimulator) {
  std::vector<std::string_view> config_names;
  for (const auto& [value, name] : enum_names(Scenario{})) config_names.push_back(name);
  const auto sim_names = sim::SimWorld::scenario_names();
  EXPECT_EQ(config_names, std::vector<std::string_view>(sim_names.begin(), sim_names.end()));
  for (const std::string_view name : config_names) {
    EXPECT_TRUE(sim::SimWorld::from_scenario(name).has_value()) << name;
  }
}

}  // namespace
}  // namespace safetrack::daemon
