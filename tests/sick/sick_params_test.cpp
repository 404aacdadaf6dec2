// SickParams (sick_params.hpp alone) through the daemon's config archives, as the daemon loads it:
// every key from YAML (enums by name, nested clock and preprocessing blocks, mask and footprint
// lists), bounds errors reported with their key path, the effective config written back, and the
// schema rows.
#include <gtest/gtest.h>

#include <algorithm>
#include <string>

#include "safetrack/daemon/config_archive.hpp"
#include "safetrack/drivers/sick/sick_params.hpp"  // the light header a config loader includes

namespace safetrack::drivers::sick {
namespace {

using daemon::SchemaCollector;
using daemon::YamlReader;
using daemon::YamlWriter;

constexpr const char* kYaml = R"(
host: 10.0.0.5
port: 2111
protocol: cola_a
family: lms5xx
echo: 2
query_output_range: false
answer_timeout_s: 0.7
scan_timeout_s: 0.3
reconnect_max_s: 2.0
max_beams: 1141
clock:
  window_s: 10
  warp_threshold_s: 0.02
preprocess:
  min_range_m: 0.1
  max_range_m: 25
  shadow_angle_deg: 6
  masks:
    - {begin_deg: 170, end_deg: 190}
  footprint:
    - {x_m: 0.4, y_m: 0.3}
    - {x_m: -0.4, y_m: 0.3}
    - {x_m: -0.4, y_m: -0.3}
    - {x_m: 0.4, y_m: -0.3}
)";

// Every key loads; enums by their config names.
TEST(SickParamsConfig, LoadsEveryKey) {
  YamlReader reader(kYaml, ".");
  SickParams p;
  reader.load(p);
  ASSERT_TRUE(reader.errors().empty()) << reader.errors().front().to_string();
  EXPECT_EQ(p.host, "10.0.0.5");
  EXPECT_EQ(p.port, 2111);
  EXPECT_EQ(p.protocol, SickProtocol::kColaA);
  EXPECT_EQ(p.family, SickFamily::kLms5xx);
  EXPECT_EQ(p.echo, 2);
  EXPECT_FALSE(p.query_output_range);
  EXPECT_DOUBLE_EQ(p.answer_timeout_s, 0.7);
  EXPECT_DOUBLE_EQ(p.scan_timeout_s, 0.3);
  EXPECT_EQ(p.max_beams, 1141);
  EXPECT_EQ(p.max_points_per_batch(), 1141U);
  EXPECT_DOUBLE_EQ(p.clock.window_s, 10.0);
  EXPECT_DOUBLE_EQ(p.clock.warp_threshold_s, 0.02);
  EXPECT_DOUBLE_EQ(p.preprocess.min_range_m, 0.1);
  EXPECT_DOUBLE_EQ(p.preprocess.shadow_angle_deg, 6.0);
  ASSERT_EQ(p.preprocess.masks.size(), 1U);
  EXPECT_DOUBLE_EQ(p.preprocess.masks[0].end_deg, 190.0);
  ASSERT_EQ(p.preprocess.footprint.size(), 4U);
  EXPECT_DOUBLE_EQ(p.preprocess.footprint[2].y_m, -0.3);
}

// Bad values are reported with their key path, all at once.
TEST(SickParamsConfig, ReportsBadValues) {
  YamlReader reader("port: 70000\nprotocol: cola_c\npreprocess:\n  min_range_m: -1\n", ".");
  SickParams p;
  reader.load(p);
  std::string all;
  for (const auto& e : reader.errors()) all += e.to_string() + "\n";
  EXPECT_EQ(reader.errors().size(), 3U) << all;
  EXPECT_NE(all.find("port"), std::string::npos) << all;
  EXPECT_NE(all.find("protocol"), std::string::npos) << all;
  EXPECT_NE(all.find("preprocess.min_range_m"), std::string::npos) << all;
}

// The effective configuration written back loads to the same values.
TEST(SickParamsConfig, WriteReadRoundTrip) {
  YamlReader first(kYaml, ".");
  SickParams p;
  first.load(p);
  const std::string text = YamlWriter::write(p);
  YamlReader second(text, ".");
  SickParams q;
  second.load(q);
  ASSERT_TRUE(second.errors().empty()) << text;
  EXPECT_EQ(q.host, p.host);
  EXPECT_EQ(q.family, p.family);
  EXPECT_EQ(q.preprocess.footprint.size(), 4U);
  EXPECT_DOUBLE_EQ(q.clock.window_s, 10.0);
}

// The schema lists every parameter (what docs/CONFIG.md's table is generated from).
TEST(SickParamsConfig, SchemaRows) {
  const auto rows = SchemaCollector::collect<SickParams>();
  const auto has = [&](const std::string& key) {
    return std::any_of(rows.begin(), rows.end(), [&](const auto& r) { return r.key == key; });
  };
  EXPECT_TRUE(has("host"));
  EXPECT_TRUE(has("protocol"));
  EXPECT_TRUE(has("family"));
  EXPECT_TRUE(has("clock.window_s"));
  EXPECT_TRUE(has("preprocess.max_range_m"));
  EXPECT_TRUE(has("preprocess.masks[].begin_deg"));
  EXPECT_TRUE(has("preprocess.footprint[].x_m"));
}

}  // namespace
}  // namespace safetrack::drivers::sick
