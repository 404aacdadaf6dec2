// Conversion of parsed scans to LidarScan (drivers/hokuyo/scan_conversion.hpp): angles from the
// PP geometry, error codes, units, clustering, intensities.
#include "safetrack/drivers/hokuyo/scan_conversion.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "scip_test_util.hpp"

namespace safetrack::drivers::hokuyo {
namespace {

using test::bytes;

constexpr double kDeg = std::numbers::pi / 180.0;

SensorParameters utm() {
  return *parse_parameters_reply(bytes(test::pp_reply({})));
}

// UTM-30LX-EW: 1081 steps of 0.25 deg from -135 deg to +135 deg, counter-clockwise.
TEST(ScanConversion, UtmGeometryGivesPlusMinus135Degrees) {
  const SensorParameters pp = utm();
  EXPECT_NEAR(step_angle_rad(pp, 0), -135.0 * kDeg, 1e-12);
  EXPECT_NEAR(step_angle_rad(pp, 540), 0.0, 1e-12);
  EXPECT_NEAR(step_angle_rad(pp, 900), 90.0 * kDeg, 1e-12);
  EXPECT_NEAR(step_angle_rad(pp, 1080), 135.0 * kDeg, 1e-12);

  const ScanRequest r{ScanCommand::kMD, 0, 1080, 1, 0, 0};
  const std::string reply = test::scan_reply(r, 0, test::pattern(1081, 23, 60000));
  std::vector<std::uint32_t> raw(kMaxSteps);
  const auto s = parse_scan_reply(bytes(reply), raw, {});
  ASSERT_TRUE(s);
  std::vector<float> ranges(kMaxSteps);
  ConversionCounters c;
  const LidarScan scan = to_lidar_scan(*s, pp, 42, ranges, {}, c);
  ASSERT_EQ(scan.ranges_m.size(), 1081U);
  EXPECT_EQ(scan.stamp_ns, 42);
  EXPECT_NEAR(scan.angle_min_rad, -135.0 * kDeg, 1e-12);
  EXPECT_NEAR(scan.angle_increment_rad, 0.25 * kDeg, 1e-12);
  EXPECT_NEAR(scan.angle_min_rad + 1080 * scan.angle_increment_rad, 135.0 * kDeg, 1e-9);
  EXPECT_NEAR(scan.time_increment_s, 0.025 / 1440.0, 1e-15);
  EXPECT_TRUE(scan.intensities.empty());
}

// The geometry comes from PP, not from constants: a URG-04LX (ARES 1024, AFRT 384).
TEST(ScanConversion, UsesTheDevicesGeometry) {
  test::PpValues v;
  v.model = "URG-04LX";
  v.dmin = 20;
  v.dmax = 5600;
  v.ares = 1024;
  v.amin = 44;
  v.amax = 725;
  v.afrt = 384;
  v.scan = 600;
  const SensorParameters pp = *parse_parameters_reply(bytes(test::pp_reply(v)));
  EXPECT_NEAR(step_angle_rad(pp, 384), 0.0, 1e-12);
  EXPECT_NEAR(step_angle_rad(pp, 44), -(340.0 / 1024.0) * 2 * std::numbers::pi, 1e-12);
  EXPECT_NEAR(pp.step_time_s(), 0.1 / 1024.0, 1e-15);
}

// Values below DMIN are error codes (NaN), above DMAX no return (+inf), else mm -> m.
TEST(ScanConversion, ClassifiesErrorCodesAndConvertsUnits) {
  const SensorParameters pp = utm();
  const ScanRequest r{ScanCommand::kMD, 540, 544, 1, 0, 0};
  const std::vector<std::uint32_t> v{1, 22, 23, 60000, 65533};
  std::vector<std::uint32_t> raw(8);
  const auto s = parse_scan_reply(bytes(test::scan_reply(r, 0, v)), raw, {});
  ASSERT_TRUE(s);
  std::vector<float> ranges(8);
  ConversionCounters c;
  const LidarScan scan = to_lidar_scan(*s, pp, 0, ranges, {}, c);
  ASSERT_EQ(scan.ranges_m.size(), 5U);
  EXPECT_TRUE(std::isnan(scan.ranges_m[0]));
  EXPECT_TRUE(std::isnan(scan.ranges_m[1]));
  EXPECT_FLOAT_EQ(scan.ranges_m[2], 0.023F);
  EXPECT_FLOAT_EQ(scan.ranges_m[3], 60.0F);
  EXPECT_TRUE(std::isinf(scan.ranges_m[4]));
  EXPECT_EQ(c.error_codes, 2U);
  EXPECT_EQ(c.beyond_max, 1U);
  EXPECT_NEAR(scan.angle_min_rad, 0.0, 1e-12);
}

// A cluster of c steps is one value at the cluster's centre; the increment is c steps.
TEST(ScanConversion, ClusterValuesSitAtTheClusterCentre) {
  const SensorParameters pp = utm();
  const ScanRequest r{ScanCommand::kME, 0, 1080, 3, 0, 0};
  const auto ranges = test::pattern(361, 23, 60000);
  const auto intens = test::pattern(361, 0, 5000);
  std::vector<std::uint32_t> raw(kMaxSteps);
  std::vector<std::uint32_t> raw_i(kMaxSteps);
  const auto s = parse_scan_reply(bytes(test::scan_reply(r, 0, ranges, intens)), raw, raw_i);
  ASSERT_TRUE(s);
  std::vector<float> out(kMaxSteps);
  std::vector<float> out_i(kMaxSteps);
  ConversionCounters c;
  const LidarScan scan = to_lidar_scan(*s, pp, 0, out, out_i, c);
  EXPECT_NEAR(scan.angle_min_rad, step_angle_rad(pp, 1), 1e-12);
  EXPECT_NEAR(scan.angle_increment_rad, 0.75 * kDeg, 1e-12);
  EXPECT_NEAR(scan.time_increment_s, 3 * 0.025 / 1440.0, 1e-15);
  ASSERT_EQ(scan.intensities.size(), 361U);
  EXPECT_FLOAT_EQ(scan.intensities[7], static_cast<float>(intens[7]));
}

}  // namespace
}  // namespace safetrack::drivers::hokuyo
