// Fuzz target of the SICK codec: arbitrary bytes through the Framer (in input-chosen chunk sizes)
// and every parser (split, answers, error answers, LMDscandata, conversion to LidarScan,
// preprocessing), in both encodings. Nothing may crash, hang, read out of bounds or throw.
//
// Input layout: byte 0 bit 0 = encoding (0 CoLa-B, 1 CoLa-A), bits 1..7 = chunk-size seed;
// the rest is the byte stream as it would arrive from the device.
//
// Built two ways (tests/fuzz/sick/CMakeLists.txt): as a libFuzzer binary with clang and
// -DSAFETRACK_BUILD_FUZZ=ON, and always as a plain regression driver that replays the seed
// corpus and the regression inputs (tests/fuzz/common/fuzz_replay_main.cpp).
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "safetrack/drivers/lidar_scan.hpp"
#include "safetrack/drivers/plausibility.hpp"
#include "safetrack/drivers/sick/cola.hpp"
#include "safetrack/drivers/sick/scan_convert.hpp"
#include "safetrack/drivers/sick/scan_data.hpp"

namespace {

using namespace safetrack::drivers;
using namespace safetrack::drivers::sick;

void parse_everything(std::span<const std::byte> payload, Encoding enc) {
  static std::vector<std::uint16_t> raw(70000);
  static std::vector<float> ranges(70000), intensities(70000);
  static std::vector<safetrack::ObstaclePoint> points(70000);
  static const LidarPreprocessor pre(
      LidarPreprocessParams{0.05,
                            30.0,
                            8.0,
                            {{170.0, 190.0}},
                            {{0.3, 0.3}, {-0.3, 0.3}, {-0.3, -0.3}, {0.3, -0.3}},
                            0.02},
      SensorMount{0.2, 0.0, 0.3, 0.5});

  (void)parse_scan_data(payload, enc);
  const auto t = split_telegram(payload, enc);
  if (!t) return;
  (void)parse_error_answer(*t);
  (void)parse_output_range(*t);
  (void)parse_device_ident(*t);
  (void)parse_answer_byte(*t, t->type, t->name);
  const auto s = parse_scan_data(*t);
  if (!s) return;
  (void)classify_device_status(s->header.device_status);
  for (const Channel& c : s->channels_16bit()) (void)c.decode(raw);
  for (const Channel& c : s->channels_8bit()) (void)c.decode(raw);
  for (int echo = 1; echo <= 2; ++echo) {
    const auto ls = to_lidar_scan(*s, angle_convention(SickFamily::kTim), 0,
                                  ScanBuffers{raw, ranges, intensities}, echo);
    if (!ls) continue;
    const ScanReturns returns = count_returns(ls->ranges_m, 0.1);
    if (returns.valid > returns.beams || returns.near_field > returns.valid) __builtin_trap();
    (void)PlausibilityMonitor(PlausibilityParams{}).update(returns);
    PreprocessCounters pc;
    const std::size_t n = pre.run(*ls, points, pc);
    if (n > points.size()) __builtin_trap();
    if (pc.kept + pc.invalid + pc.out_of_range + pc.masked + pc.self_hits + pc.shadows +
            pc.dropped_full !=
        ls->ranges_m.size()) {
      __builtin_trap();  // every ray is accounted for exactly once
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const Encoding enc = (data[0] & 1) != 0 ? Encoding::kColaA : Encoding::kColaB;
  std::uint32_t seed = data[0] >> 1;
  const std::span<const std::byte> stream(reinterpret_cast<const std::byte*>(data + 1), size - 1);

  // Directly as one frame and as one payload.
  if (const auto p = unframe(stream, enc)) parse_everything(*p, enc);
  parse_everything(stream, enc);

  // As a TCP stream in chunks through a small framer (so oversize and compaction are exercised).
  Framer framer(enc, 4096);
  std::size_t pos = 0;
  int guard = 0;
  while (pos < stream.size() && ++guard < 100000) {
    seed = seed * 1103515245U + 12345U;
    const std::size_t chunk = 1 + (seed >> 16) % 2048;
    pos += framer.push(stream.subspan(pos, std::min(chunk, stream.size() - pos)));
    for (auto p = framer.next(); !p.empty(); p = framer.next()) parse_everything(p, enc);
  }
  return 0;
}
