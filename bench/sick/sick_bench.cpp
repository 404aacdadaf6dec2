// The SICK driver's per-scan work on one LMS5xx scan of 1141 beams (190 deg, 1/6 deg, DIST1 +
// RSSI1), encoded once with the project's encoder:
//   * BM_ParseScan:          split_telegram + parse_scan_data (header walk, data left in place)
//   * BM_ParsePreprocess:    + to_lidar_scan (decode, scale, angles) + LidarPreprocessor::run
//                            (range gates, a mask, an 8-vertex footprint, veiling filter, mount)
//   * BM_FramerParsePreprocess: the same starting from the raw frame bytes through the Framer.
// Each reports ns per scan, scans/s and heap allocations per scan (must be 0).
// Run (not sanitized):  bench_sick --benchmark_repetitions=5
#include <benchmark/benchmark.h>

#include <cmath>
#include <vector>

#include "safetrack/drivers/lidar_scan.hpp"
#include "safetrack/drivers/sick/cola.hpp"
#include "safetrack/drivers/sick/scan_convert.hpp"
#include "safetrack/drivers/sick/scan_data.hpp"

#include "alloc_count.hpp"

namespace {

using namespace safetrack;
using namespace safetrack::drivers;
using namespace safetrack::drivers::sick;

constexpr int kBeams = 1141;

struct Fixture {
  std::vector<std::uint16_t> dist, rssi;
  std::vector<std::byte> frame;
  std::size_t frame_size{0};
  std::vector<std::uint16_t> raw = std::vector<std::uint16_t>(kBeams);
  std::vector<float> ranges = std::vector<float>(kBeams), intensities = std::vector<float>(kBeams);
  std::vector<ObstaclePoint> points = std::vector<ObstaclePoint>(kBeams);
  LidarPreprocessor pre{[] {
                          LidarPreprocessParams p;
                          p.masks = {{170.0, 190.0}};
                          p.footprint = {{0.5, 0.2},   {0.4, 0.35},   {-0.4, 0.35}, {-0.5, 0.2},
                                         {-0.5, -0.2}, {-0.4, -0.35}, {0.4, -0.35}, {0.5, -0.2}};
                          return p;
                        }(),
                        SensorMount{0.45, 0.0, 0.25, 0.0}};

  explicit Fixture(Encoding enc) {
    dist.resize(kBeams);
    rssi.resize(kBeams);
    for (int i = 0; i < kBeams; ++i) {
      // A room with a person and a pole: depth edges for the veiling filter, a few no-echo codes.
      double r = 6.0 + 2.0 * std::sin(i * 0.01);
      if (i > 400 && i < 440) r = 1.8;
      if (i == 700) r = 0.9;
      dist[i] = i % 97 == 0 ? 0 : static_cast<std::uint16_t>(r * 1000.0);
      rssi[i] = static_cast<std::uint16_t>(200 + i % 50);
    }
    std::array<ChannelSpec, 2> ch{ChannelSpec{"DIST1", 16, 1.0F, 0.0F, -50000, 1667, dist},
                                  ChannelSpec{"RSSI1", 16, 1.0F, 0.0F, -50000, 1667, rssi}};
    ScanDataSpec spec;
    spec.header.serial_number = 12345678;
    spec.header.scan_frequency_centihz = 2500;
    spec.header.measurement_frequency_100hz = 540;
    spec.header.time_since_power_on_us = 1'000'000;
    spec.header.time_of_transmission_us = 1'010'000;
    spec.channels = ch;
    spec.time = DeviceTime{2024, 1, 2, 3, 4, 5, 6};
    frame.resize(max_scan_frame_bytes(kBeams, 2, enc));
    frame_size = *encode_scan_data(spec, enc, frame);
  }

  std::span<const std::byte> payload(Encoding enc) const {
    return *unframe(std::span(frame).first(frame_size), enc);
  }

  std::size_t parse_preprocess(std::span<const std::byte> p, Encoding enc) {
    const auto t = split_telegram(p, enc);
    const auto s = parse_scan_data(*t);
    const auto ls = to_lidar_scan(*s, angle_convention(SickFamily::kLms5xx), 0,
                                  ScanBuffers{raw, ranges, intensities});
    PreprocessCounters c;
    return pre.run(*ls, points, c);
  }
};

void report(benchmark::State& state, std::uint64_t allocs_before) {
  state.counters["scans_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["allocs_per_scan"] = benchmark::Counter(
      static_cast<double>(bench::allocations() - allocs_before) /
      static_cast<double>(std::max<benchmark::IterationCount>(state.iterations(), 1)));
}

void BM_ParseScan(benchmark::State& state) {
  const auto enc = static_cast<Encoding>(state.range(0));
  Fixture f(enc);
  const auto p = f.payload(enc);
  const std::uint64_t before = bench::allocations();
  for (auto _ : state) {
    bench::count_allocations(true);
    auto s = parse_scan_data(p, enc);
    bench::count_allocations(false);
    benchmark::DoNotOptimize(s);
  }
  report(state, before);
}
BENCHMARK(BM_ParseScan)->Arg(0)->Arg(1)->ArgName("cola_a");

void BM_ParsePreprocess(benchmark::State& state) {
  const auto enc = static_cast<Encoding>(state.range(0));
  Fixture f(enc);
  const auto p = f.payload(enc);
  const std::uint64_t before = bench::allocations();
  for (auto _ : state) {
    bench::count_allocations(true);
    const std::size_t n = f.parse_preprocess(p, enc);
    bench::count_allocations(false);
    benchmark::DoNotOptimize(n);
  }
  report(state, before);
}
BENCHMARK(BM_ParsePreprocess)->Arg(0)->Arg(1)->ArgName("cola_a");

void BM_FramerParsePreprocess(benchmark::State& state) {
  const auto enc = static_cast<Encoding>(state.range(0));
  Fixture f(enc);
  Framer framer(enc, 65536);
  const std::span<const std::byte> bytes(f.frame.data(), f.frame_size);
  const std::uint64_t before = bench::allocations();
  for (auto _ : state) {
    bench::count_allocations(true);
    framer.push(bytes);
    const std::size_t n = f.parse_preprocess(framer.next(), enc);
    bench::count_allocations(false);
    benchmark::DoNotOptimize(n);
  }
  report(state, before);
}
BENCHMARK(BM_FramerParsePreprocess)->Arg(0)->Arg(1)->ArgName("cola_a");

}  // namespace

BENCHMARK_MAIN();
