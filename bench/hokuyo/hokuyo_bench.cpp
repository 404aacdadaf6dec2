// bench_hokuyo: one UTM-30LX-EW scan of 1081 steps (MD, 3-char ranges, ray-cast from the
// simulated world and encoded with the device-side writer) through the framer, the parser, the
// conversion to LidarScan and the shared LidarPreprocessor. Reports ns per scan, scans/s and
// heap allocations per scan (goal: < 20 us, zero allocations). Figures and the command are in
// docs/drivers/hokuyo.md, "Benchmark".
#include <benchmark/benchmark.h>

#include <cmath>
#include <string>
#include <vector>

#include "safetrack/drivers/hokuyo/reply_framer.hpp"
#include "safetrack/drivers/hokuyo/scan_conversion.hpp"
#include "safetrack/drivers/hokuyo/scip_reply.hpp"
#include "safetrack/drivers/hokuyo/scip_writer.hpp"
#include "safetrack/drivers/lidar_scan.hpp"
#include "safetrack/drivers/sim/sim_lidar.hpp"
#include "safetrack/drivers/sim/sim_world.hpp"

// Every heap allocation of the process is counted (alloc_count.cpp replaces operator new).
std::size_t heap_allocations();

namespace {

using namespace safetrack;
using namespace safetrack::drivers::hokuyo;

constexpr ScanRequest kRequest{ScanCommand::kMD, 0, 1080, 1, 0, 0};

SensorParameters utm() {
  SensorParameters p;
  p.model.assign("UTM-30LX-EW");
  p.dmin_mm = 23;
  p.dmax_mm = 60000;
  p.ares = 1440;
  p.amin = 0;
  p.amax = 1080;
  p.afrt = 540;
  p.scan_rpm = 2400;
  return p;
}

/// One streamed scan of the walk_around world, as the device sends it.
std::string encoded_scan() {
  auto world = sim::SimWorld::from_scenario("walk_around");
  sim::SimLidarParams lp;
  lp.beams = 1081;
  lp.max_range_m = 60.0;
  sim::SimLidar lidar(*world, sim::LidarMount{}, lp, 0, 1);
  std::vector<float> r(1081);
  (void)lidar.ranges(3.0, r);
  std::vector<std::uint32_t> mm(1081);
  for (std::size_t i = 0; i < r.size(); ++i) {
    mm[i] = std::isfinite(r[i]) ? static_cast<std::uint32_t>(r[i] * 1000.0F) : 1U;
  }
  std::string buf(scan_reply_bytes(15, 1081, 3), '\0');
  ReplyWriter w(buf);
  w.echo("MD0000108001000").status("99").timestamp(123456).data(mm, {}, 3).end();
  buf.resize(w.size());
  return buf;
}

drivers::LidarPreprocessParams preprocess_params() {
  drivers::LidarPreprocessParams p;
  p.masks.push_back({170.0, 190.0});
  p.footprint = {{0.4, 0.3}, {-0.4, 0.3}, {-0.4, -0.3}, {0.4, -0.3}};
  return p;
}

struct Pipeline {
  std::string reply = encoded_scan();
  ReplyFramer framer;
  std::vector<std::uint32_t> raw = std::vector<std::uint32_t>(kMaxSteps);
  std::vector<float> ranges = std::vector<float>(kMaxSteps);
  std::vector<ObstaclePoint> out = std::vector<ObstaclePoint>(2048);
  SensorParameters pp = utm();
  drivers::LidarPreprocessor pre{preprocess_params(), drivers::SensorMount{0.3, 0.0, 0.2, 0.0}};

  std::span<const std::byte> bytes() const {
    return std::as_bytes(std::span<const char>(reply.data(), reply.size()));
  }
};

void report(benchmark::State& state, std::size_t allocations) {
  state.counters["scans_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["allocs_per_scan"] =
      static_cast<double>(allocations) / static_cast<double>(state.iterations());
}

// Framing and parsing only (checksums of all 52 lines, 1081 values decoded).
void BM_FrameAndParse(benchmark::State& state) {
  Pipeline p;
  const std::size_t before = heap_allocations();
  for (auto _ : state) {
    (void)p.framer.feed(p.bytes());
    const auto frame = p.framer.next();
    const auto scan = parse_scan_reply(*frame, p.raw, {});
    benchmark::DoNotOptimize(scan->ranges_mm.data());
  }
  report(state, heap_allocations() - before);
}
BENCHMARK(BM_FrameAndParse);

// The driver's per-scan work: frame, parse, convert, preprocess (mask, footprint, shadows).
void BM_ParseAndPreprocess(benchmark::State& state) {
  Pipeline p;
  std::size_t kept = 0;
  const std::size_t before = heap_allocations();
  for (auto _ : state) {
    (void)p.framer.feed(p.bytes());
    const auto frame = p.framer.next();
    const auto scan = parse_scan_reply(*frame, p.raw, {});
    ConversionCounters cc;
    const drivers::LidarScan ls = to_lidar_scan(*scan, p.pp, 0, p.ranges, {}, cc);
    drivers::PreprocessCounters pc;
    kept = p.pre.run(ls, p.out, pc);
    benchmark::DoNotOptimize(p.out.data());
  }
  report(state, heap_allocations() - before);
  state.counters["points_kept"] = static_cast<double>(kept);
}
BENCHMARK(BM_ParseAndPreprocess);

}  // namespace

BENCHMARK_MAIN();
