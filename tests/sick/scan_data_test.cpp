// LMDscandata: the real TiM capture decoded field by field (values read from the bytes by hand),
// encoder/parser round trips in both encodings, CoLa-A name blocks with spaces, and the
// conversion to a LidarScan (scale factor, angle convention, invalid codes).
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include "safetrack/drivers/sick/scan_convert.hpp"
#include "safetrack/drivers/sick/scan_data.hpp"
#include "sick_test_util.hpp"

namespace safetrack::drivers::sick {
namespace {

using sick_test::kTimFrameBytes;
using sick_test::kTimFrames;
using sick_test::text_bytes;

constexpr double kDeg = std::numbers::pi / 180.0;

std::span<const std::byte> frame(const std::vector<std::byte>& capture, std::size_t k) {
  return std::span(capture).subspan(k * kTimFrameBytes, kTimFrameBytes);
}

// The first real telegram: every header field, both channels, the trailer blocks.
TEST(ScanDataRealTim, FirstTelegramEveryField) {
  const auto cap = sick_test::tim_capture();
  ASSERT_EQ(cap.size(), kTimFrames * kTimFrameBytes);
  const auto payload = unframe(frame(cap, 0), Encoding::kColaB);
  ASSERT_TRUE(payload.has_value());
  EXPECT_EQ(payload->size(), 3365U);
  const auto s = parse_scan_data(*payload, Encoding::kColaB);
  ASSERT_TRUE(s.has_value()) << to_string(s.error());
  EXPECT_EQ(s->type, CommandType::kSSN);
  const ScanHeader& h = s->header;
  EXPECT_EQ(h.version, 1);
  EXPECT_EQ(h.device_number, 1);
  EXPECT_EQ(h.serial_number, 18480390U);  // 0x0119FD06
  EXPECT_EQ(h.device_status[0], 0);
  EXPECT_EQ(h.device_status[1], 0);
  EXPECT_EQ(h.telegram_counter, 44977);
  EXPECT_EQ(h.scan_counter, 44981);
  EXPECT_EQ(h.time_since_power_on_us, 3014133219U);
  EXPECT_EQ(h.time_of_transmission_us, 3014139433U);
  EXPECT_EQ(h.input_status[0], 0);
  EXPECT_EQ(h.input_status[1], 0);
  EXPECT_EQ(h.output_status[0], 8);
  EXPECT_EQ(h.output_status[1], 0);
  EXPECT_EQ(h.layer_angle, 0);
  EXPECT_EQ(h.scan_frequency_centihz, 1500U);  // 15 Hz
  EXPECT_DOUBLE_EQ(h.scan_frequency_hz(), 15.0);
  EXPECT_EQ(h.measurement_frequency_100hz, 162U);  // 16.2 kHz
  EXPECT_EQ(s->encoder_count, 0);

  ASSERT_EQ(s->channel16_count, 2);
  const Channel& d = s->channels16[0];
  EXPECT_EQ(d.name, "DIST1");
  EXPECT_EQ(d.kind, ChannelKind::kDistance);
  EXPECT_EQ(d.echo, 1);
  EXPECT_EQ(d.bits, 16);
  EXPECT_FLOAT_EQ(d.scale, 1.0F);
  EXPECT_FLOAT_EQ(d.offset, 0.0F);
  EXPECT_EQ(d.start_angle_1e4deg, -450000);  // -45 deg
  EXPECT_EQ(d.step_1e4deg, 3333);            // 0.3333 deg
  EXPECT_EQ(d.count, 811);
  std::vector<std::uint16_t> v(811);
  ASSERT_EQ(d.decode(v), 811U);
  EXPECT_EQ(v[0], 626);
  EXPECT_EQ(v[1], 657);
  EXPECT_EQ(v[2], 616);
  EXPECT_EQ(v[3], 2);  // no echo: status code, RSSI 0
  EXPECT_EQ(v[405], 1290);
  EXPECT_EQ(v[808], 178);
  EXPECT_EQ(v[810], 176);
  const Channel& r = s->channels16[1];
  EXPECT_EQ(r.name, "RSSI1");
  EXPECT_EQ(r.kind, ChannelKind::kRssi);
  EXPECT_EQ(r.count, 811);
  EXPECT_EQ(r.start_angle_1e4deg, -450000);
  ASSERT_EQ(r.decode(v), 811U);
  EXPECT_EQ(v[0], 8177);
  EXPECT_EQ(v[3], 0);
  EXPECT_EQ(v[810], 9461);

  EXPECT_EQ(s->channel8_count, 0);
  EXPECT_FALSE(s->position.has_value());
  EXPECT_FALSE(s->name.has_value());
  EXPECT_FALSE(s->comment.has_value());
  ASSERT_TRUE(s->time.has_value());  // 1970-01-01 00:50:14.136000: the device's own clock
  EXPECT_EQ(s->time->year, 1970);
  EXPECT_EQ(s->time->month, 1);
  EXPECT_EQ(s->time->day, 1);
  EXPECT_EQ(s->time->hour, 0);
  EXPECT_EQ(s->time->minute, 50);
  EXPECT_EQ(s->time->second, 14);
  EXPECT_EQ(s->time->microsecond, 136000U);
  EXPECT_FALSE(s->event.has_value());
  EXPECT_EQ(s->trailing_bytes, 0U);
}

// All 16 telegrams parse; counters step by one and the device clock by one scan period.
TEST(ScanDataRealTim, AllTelegramsConsistent) {
  const auto cap = sick_test::tim_capture();
  for (std::size_t k = 0; k < kTimFrames; ++k) {
    const auto s = parse_scan_data(*unframe(frame(cap, k), Encoding::kColaB), Encoding::kColaB);
    ASSERT_TRUE(s.has_value()) << k;
    EXPECT_EQ(s->header.telegram_counter, 44977 + k);
    EXPECT_EQ(s->header.scan_counter, 44981 + k);
    if (k > 0) {
      const auto prev =
          parse_scan_data(*unframe(frame(cap, k - 1), Encoding::kColaB), Encoding::kColaB);
      const double dt_us = s->header.time_since_power_on_us - prev->header.time_since_power_on_us;
      EXPECT_NEAR(dt_us, 1e6 / 15.0, 100.0) << k;  // 15 Hz
    }
    // Transmission follows the first beam by a few milliseconds.
    const auto lag = s->header.time_of_transmission_us - s->header.time_since_power_on_us;
    EXPECT_GT(lag, 5000U);
    EXPECT_LT(lag, 8000U);
  }
}

// The device status bytes of the real TiM telegrams (0 0), and the same real telegram with the
// status bytes at offset 32/33 set to each value of SICK's LMDscandata listing: the second byte
// is the state (1 error, 2 contamination warning, 4 contamination error, 5 both errors); a
// non-zero first byte ("1 0": data output while the laser is off) is no device error, so a real
// LMS111's first frames after the start of measurement are not dropped as device errors.
TEST(ScanDataRealTim, DeviceStatusBytes) {
  const auto cap = sick_test::tim_capture();
  for (std::size_t k = 0; k < kTimFrames; ++k) {
    const auto s = parse_scan_data(*unframe(frame(cap, k), Encoding::kColaB), Encoding::kColaB);
    ASSERT_TRUE(s.has_value());
    EXPECT_EQ(s->header.device_status, (std::array<std::uint8_t, 2>{0, 0})) << k;
    const DeviceStatusInfo i = classify_device_status(s->header.device_status);
    EXPECT_FALSE(i.device_error || i.contamination_warning || i.contamination_error || i.laser_off);
  }
  struct Case {
    std::uint8_t first, second;
    bool error, warning, contamination, laser_off;
  };
  const Case cases[] = {
      {1, 0, false, false, false, true}, {0, 1, true, false, false, false},
      {0, 2, false, true, false, false}, {0, 4, false, false, true, false},
      {0, 5, true, false, true, false},  {0, 8, true, false, false, false},  // undocumented
  };
  for (const Case& c : cases) {
    std::vector<std::byte> f(frame(cap, 0).begin(), frame(cap, 0).end());
    f[32] = static_cast<std::byte>(c.first);
    f[33] = static_cast<std::byte>(c.second);
    f.back() = static_cast<std::byte>(
        xor_checksum(std::span<const std::byte>(f).subspan(8, f.size() - kColaBOverhead)));
    const auto payload = unframe(f, Encoding::kColaB);
    ASSERT_TRUE(payload.has_value());
    const auto s = parse_scan_data(*payload, Encoding::kColaB);
    ASSERT_TRUE(s.has_value());
    const DeviceStatusInfo i = classify_device_status(s->header.device_status);
    const std::string what = std::to_string(c.first) + " " + std::to_string(c.second);
    EXPECT_EQ(i.device_error, c.error) << what;
    EXPECT_EQ(i.contamination_warning, c.warning) << what;
    EXPECT_EQ(i.contamination_error, c.contamination) << what;
    EXPECT_EQ(i.laser_off, c.laser_off) << what;
  }
}

// The real scan as a LidarScan: metres, TiM angles (-45..225 deg device -> -135..135 deg sensor,
// counter-clockwise), invalid status codes as NaN, intensities, 1/16.2 kHz between beams.
TEST(ScanDataRealTim, ConvertsToSensorFrame) {
  const auto cap = sick_test::tim_capture();
  const auto s = parse_scan_data(*unframe(frame(cap, 0), Encoding::kColaB), Encoding::kColaB);
  ASSERT_TRUE(s.has_value());
  std::vector<std::uint16_t> raw(1000);
  std::vector<float> ranges(1000), intens(1000);
  const auto ls =
      to_lidar_scan(*s, angle_convention(SickFamily::kTim), 42, ScanBuffers{raw, ranges, intens});
  ASSERT_TRUE(ls.has_value());
  EXPECT_EQ(ls->stamp_ns, 42);
  ASSERT_EQ(ls->ranges_m.size(), 811U);
  ASSERT_EQ(ls->intensities.size(), 811U);
  EXPECT_NEAR(ls->angle_min_rad, -135.0 * kDeg, 1e-9);
  EXPECT_NEAR(ls->angle_increment_rad, 0.3333 * kDeg, 1e-12);
  // Beam 405 is forward up to the device's 0.3333 (not 1/3) deg step: -45 + 405 * 0.3333.
  EXPECT_NEAR(ls->angle_min_rad + 405 * ls->angle_increment_rad, -0.0135 * kDeg, 1e-9);
  EXPECT_NEAR(ls->angle_min_rad + 810 * ls->angle_increment_rad, 134.973 * kDeg, 1e-6);
  EXPECT_NEAR(ls->time_increment_s, 0.3333 / 360.0 / 15.0, 1e-12);
  EXPECT_NEAR(ls->time_increment_s, 1.0 / 16200.0, 2e-8);
  EXPECT_FLOAT_EQ(ls->ranges_m[0], 0.626F);
  EXPECT_FLOAT_EQ(ls->ranges_m[405], 1.290F);
  EXPECT_TRUE(std::isnan(ls->ranges_m[3]));
  EXPECT_FLOAT_EQ(ls->intensities[0], 8177.0F);
  int valid = 0;
  for (const float r : ls->ranges_m) valid += std::isfinite(r) ? 1 : 0;
  EXPECT_EQ(valid, 797);  // 14 beams carry the status code 2
}

// Every prefix of a real telegram is an error value, never a crash or a wrong success.
TEST(ScanDataRealTim, TruncationsAreErrors) {
  const auto cap = sick_test::tim_capture();
  const auto payload = *unframe(frame(cap, 0), Encoding::kColaB);
  for (std::size_t n = 0; n < payload.size(); ++n) {
    const auto s = parse_scan_data(payload.first(n), Encoding::kColaB);
    EXPECT_FALSE(s.has_value()) << n;
  }
}

ScanDataSpec sample_spec(std::span<const std::uint16_t> dist, std::span<const std::uint16_t> rssi,
                         std::array<ChannelSpec, 3>& ch, std::span<const Encoder> enc) {
  ch[0] = ChannelSpec{"DIST1", 16, 2.0F, 0.0F, -50000, 1667, dist};
  ch[1] = ChannelSpec{"RSSI1", 8, 1.0F, 0.0F, -50000, 1667, rssi};
  ch[2] = ChannelSpec{"DIST2", 16, 1.0F, 0.5F, -50000, 1667, dist};
  ScanDataSpec spec;
  spec.type = CommandType::kSRA;
  spec.header.version = 1;
  spec.header.device_number = 7;
  spec.header.serial_number = 0xDEADBEEF;
  spec.header.device_status = {0, 2};
  spec.header.telegram_counter = 65535;
  spec.header.scan_counter = 12;
  spec.header.time_since_power_on_us = 4294967000U;
  spec.header.time_of_transmission_us = 100U;
  spec.header.input_status = {1, 0};
  spec.header.output_status = {0, 7};
  spec.header.layer_angle = 3;
  spec.header.scan_frequency_centihz = 2500;
  spec.header.measurement_frequency_100hz = 540;
  spec.encoders = enc;
  spec.channels = ch;
  spec.position = ScanPosition{1.5F, -2.0F, 0.25F, 0.0F, 0.1F, -3.0F, 3};
  spec.name = "not defined";
  spec.comment = "front left lidar";
  spec.time = DeviceTime{2024, 12, 31, 23, 59, 58, 999999};
  spec.event = ScanEvent{"FDIN", 123456, 789, -45};
  return spec;
}

// Encode then parse gives every field back, in both encodings: 16- and 8-bit channels, encoders,
// signed angles, scale and offset, and all trailer blocks.
TEST(ScanDataCodec, RoundTripEveryField) {
  const std::vector<std::uint16_t> dist{0, 1, 16, 1000, 65535, 1234};
  const std::vector<std::uint16_t> rssi{0, 255, 17, 128, 1, 2};
  const std::array<Encoder, 2> encs{Encoder{0xFFFFFFFF, 12}, Encoder{5, 65535}};
  for (const Encoding enc : {Encoding::kColaB, Encoding::kColaA}) {
    std::array<ChannelSpec, 3> ch{};
    const ScanDataSpec spec = sample_spec(dist, rssi, ch, encs);
    std::vector<std::byte> buf(max_scan_frame_bytes(dist.size(), 3, enc));
    const auto n = encode_scan_data(spec, enc, buf);
    ASSERT_TRUE(n.has_value());
    const auto payload = unframe(std::span(buf).first(*n), enc);
    ASSERT_TRUE(payload.has_value());
    const auto s = parse_scan_data(*payload, enc);
    ASSERT_TRUE(s.has_value()) << to_string(s.error());
    EXPECT_EQ(s->type, CommandType::kSRA);
    EXPECT_EQ(s->header.serial_number, 0xDEADBEEFU);
    EXPECT_EQ(s->header.device_status[1], 2);
    EXPECT_EQ(s->header.telegram_counter, 65535);
    EXPECT_EQ(s->header.time_since_power_on_us, 4294967000U);
    EXPECT_EQ(s->header.output_status[1], 7);
    EXPECT_EQ(s->header.layer_angle, 3);
    EXPECT_EQ(s->header.measurement_frequency_100hz, 540U);
    ASSERT_EQ(s->encoder_count, 2);
    EXPECT_EQ(s->encoders[0].position, 0xFFFFFFFFU);
    EXPECT_EQ(s->encoders[1].speed, 65535);
    ASSERT_EQ(s->channel16_count, 2);
    ASSERT_EQ(s->channel8_count, 1);
    EXPECT_EQ(s->channels16[1].name, "DIST2");
    EXPECT_FLOAT_EQ(s->channels16[1].offset, 0.5F);
    EXPECT_FLOAT_EQ(s->channels16[0].scale, 2.0F);
    EXPECT_EQ(s->channels16[0].start_angle_1e4deg, -50000);
    EXPECT_EQ(s->channels8[0].name, "RSSI1");
    EXPECT_EQ(s->channels8[0].bits, 8);
    std::vector<std::uint16_t> out(6);
    ASSERT_EQ(s->channels16[0].decode(out), 6U);
    EXPECT_EQ(out, dist);
    ASSERT_EQ(s->channels8[0].decode(out), 6U);
    EXPECT_EQ(out, rssi);
    ASSERT_TRUE(s->position.has_value());
    EXPECT_FLOAT_EQ(s->position->y, -2.0F);
    EXPECT_EQ(s->position->rotation_type, 3);
    EXPECT_EQ(s->name, "not defined");
    EXPECT_EQ(s->comment, "front left lidar");
    ASSERT_TRUE(s->time.has_value());
    EXPECT_EQ(s->time->year, 2024);
    EXPECT_EQ(s->time->microsecond, 999999U);
    ASSERT_TRUE(s->event.has_value());
    EXPECT_EQ(s->event->type, "FDIN");
    EXPECT_EQ(s->event->encoder_position, 123456U);
    EXPECT_EQ(s->event->angle_1e4deg, -45);
    EXPECT_EQ(s->trailing_bytes, 0U);
  }
}

// A hand-written CoLa-A telegram whose name block contains a space ("1 B not defined"): the
// string is taken by its length, not by tokens, and the fields after it still parse.
TEST(ScanDataCodec, ColaANameBlockWithSpaces) {
  const std::string text =
      "sSN LMDscandata 1 1 89A27F 0 0 1A2B 1A2C 3B9ACA00 3B9AE0F0 0 0 0 0 0 5DC A2 0 1 DIST1 "
      "40000000 00000000 FFF92230 D05 3 64 0 1F4 0 0 1 B not defined 1 4 a b  1 7E8 C 1F 17 3B "
      "3B F423F 0";
  const auto payload = text_bytes(text);
  const auto s = parse_scan_data(payload, Encoding::kColaA);
  ASSERT_TRUE(s.has_value()) << to_string(s.error());
  EXPECT_EQ(s->header.serial_number, 0x89A27FU);
  EXPECT_EQ(s->header.telegram_counter, 0x1A2B);
  EXPECT_EQ(s->header.time_since_power_on_us, 1000000000U);
  EXPECT_EQ(s->header.scan_frequency_centihz, 1500U);
  ASSERT_EQ(s->channel16_count, 1);
  const Channel& d = s->channels16[0];
  EXPECT_FLOAT_EQ(d.scale, 2.0F);  // 40000000 = 2.0f
  EXPECT_EQ(d.start_angle_1e4deg, -450000);
  EXPECT_EQ(d.count, 3);
  std::vector<std::uint16_t> v(3);
  ASSERT_EQ(d.decode(v), 3U);
  EXPECT_EQ(v, (std::vector<std::uint16_t>{100, 0, 500}));
  ASSERT_TRUE(s->name.has_value());
  EXPECT_EQ(*s->name, "not defined");
  ASSERT_TRUE(s->comment.has_value());
  EXPECT_EQ(*s->comment, "a b ");  // four characters, spaces included
  ASSERT_TRUE(s->time.has_value());
  EXPECT_EQ(s->time->year, 2024);
  EXPECT_EQ(s->time->second, 59);
  EXPECT_EQ(s->time->microsecond, 999999U);
  EXPECT_FALSE(s->event.has_value());

  // The scale factor is applied: raw 100 * 2.0 = 200 mm.
  std::vector<std::uint16_t> raw(8);
  std::vector<float> ranges(8);
  const auto ls =
      to_lidar_scan(*s, angle_convention(SickFamily::kTim), 0, ScanBuffers{raw, ranges, {}});
  ASSERT_TRUE(ls.has_value());
  EXPECT_FLOAT_EQ(ls->ranges_m[0], 0.2F);
  EXPECT_TRUE(std::isnan(ls->ranges_m[1]));
  EXPECT_FLOAT_EQ(ls->ranges_m[2], 1.0F);
  EXPECT_TRUE(ls->intensities.empty());
}

// Malformed CoLa-A scans are errors, not crashes: a bad token, a lying string length.
TEST(ScanDataCodec, ColaAErrors) {
  const auto bad = text_bytes("sSN LMDscandata 1 1 89A27Z");
  EXPECT_EQ(parse_scan_data(bad, Encoding::kColaA).error(), ParseError::kBadToken);
  const auto lying =
      text_bytes("sSN LMDscandata 1 1 1 0 0 1 1 1 1 0 0 0 0 0 5DC A2 0 0 0 0 1 FF abc");
  EXPECT_EQ(parse_scan_data(lying, Encoding::kColaA).error(), ParseError::kTruncated);
  const auto other = text_bytes("sRA LMPoutputRange 1 D05 FFF92230 225510");
  EXPECT_EQ(parse_scan_data(other, Encoding::kColaA).error(), ParseError::kUnexpectedCommand);
  const auto many = text_bytes("sSN LMDscandata 1 1 1 0 0 1 1 1 1 0 0 0 0 0 5DC A2 0 FF");
  EXPECT_EQ(parse_scan_data(many, Encoding::kColaA).error(), ParseError::kTooManyChannels);
}

// Angle conventions: TiM/LMS put device 90 deg forward counter-clockwise; custom conventions
// (e.g. 0 deg forward, clockwise) flip the increment sign.
TEST(ScanConvert, AngleConventions) {
  const AngleConvention tim = angle_convention(SickFamily::kTim);
  EXPECT_DOUBLE_EQ(tim.to_sensor_deg(90.0), 0.0);
  EXPECT_DOUBLE_EQ(tim.to_sensor_deg(-45.0), -135.0);
  EXPECT_DOUBLE_EQ(tim.to_sensor_deg(225.0), 135.0);
  EXPECT_DOUBLE_EQ(angle_convention(SickFamily::kLms5xx).to_sensor_deg(-5.0), -95.0);
  EXPECT_DOUBLE_EQ(tim.to_device_deg(tim.to_sensor_deg(33.0)), 33.0);
  const AngleConvention cw = angle_convention(SickFamily::kCustom, AngleConvention{0.0, true});
  EXPECT_DOUBLE_EQ(cw.to_sensor_deg(30.0), -30.0);
  EXPECT_DOUBLE_EQ(cw.to_device_deg(-30.0), 30.0);

  const std::vector<std::uint16_t> dist{1000, 2000};
  std::array<ChannelSpec, 1> ch{ChannelSpec{"DIST1", 16, 1.0F, 0.0F, -450000, 10000, dist}};
  ScanDataSpec spec;
  spec.header.scan_frequency_centihz = 1000;
  spec.channels = ch;
  std::vector<std::byte> buf(512);
  const auto n = encode_scan_data(spec, Encoding::kColaB, buf);
  const auto s =
      parse_scan_data(*unframe(std::span(buf).first(*n), Encoding::kColaB), Encoding::kColaB);
  ASSERT_TRUE(s.has_value());
  std::vector<std::uint16_t> raw(4);
  std::vector<float> ranges(4);
  const auto a = to_lidar_scan(*s, cw, 0, ScanBuffers{raw, ranges, {}});
  EXPECT_NEAR(a->angle_min_rad, 45.0 * kDeg, 1e-12);
  EXPECT_NEAR(a->angle_increment_rad, -1.0 * kDeg, 1e-12);
  const auto b = to_lidar_scan(*s, tim, 0, ScanBuffers{raw, ranges, {}});
  EXPECT_NEAR(b->angle_min_rad, -135.0 * kDeg, 1e-12);
  EXPECT_NEAR(b->angle_increment_rad, 1.0 * kDeg, 1e-12);
  // Wrong echo / buffers too small are named errors.
  EXPECT_EQ(to_lidar_scan(*s, tim, 0, ScanBuffers{raw, ranges, {}}, 2).error(),
            ConvertError::kNoDistanceChannel);
  std::vector<float> tiny(1);
  EXPECT_EQ(to_lidar_scan(*s, tim, 0, ScanBuffers{raw, tiny, {}}).error(),
            ConvertError::kBufferTooSmall);
}

}  // namespace
}  // namespace safetrack::drivers::sick
