// The step test's long form as a benchmark: each case runs safetrack-latency's step test (an
// emulated SICK TiM at 15 Hz in this process, the daemon as a child, the STOP over DDS) and
// reports the latency from the last byte of the first telegram that shows the obstacle to the
// first PROTECTIVE_STOP taken, as counters in ms. One iteration per case (a run is minutes).
//
//   build/bench/latency/bench_latency [--benchmark_filter=idle]
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <string>
#include <vector>

#include "safetrack/tools/latency/stats.hpp"
#include "safetrack/tools/latency/step.hpp"

namespace {

namespace lat = safetrack::tools::latency;

int bench_steps() {
  const char* s = std::getenv("SAFETRACK_LATENCY_BENCH_STEPS");
  return s != nullptr && std::atoi(s) > 0 ? std::atoi(s) : 1000;
}

void BM_StepTest(benchmark::State& state, bool hog, bool rt) {
  if (rt && geteuid() != 0) {
    state.SkipWithError("--rt needs root");
    return;
  }
  lat::StepOptions o;
  o.steps = bench_steps();
  o.cpu_hog = hog;
  o.rt = rt;
  o.progress = false;
  const char* daemon = std::getenv("SAFETRACKD");
  o.daemon_path = daemon != nullptr ? daemon : SAFETRACKD_PATH;
  std::vector<lat::StepRecord> steps;
  int rc = 0;
  static const std::atomic<bool> kNoStop{false};
  for (auto _ : state) rc = lat::run_step(o, kNoStop, &steps);
  std::vector<std::int64_t> ns;
  int missed = 0, fail_open = 0;
  for (const auto& s : steps) {
    missed += s.missed ? 1 : 0;
    fail_open += s.fail_open;
    if (!s.missed) ns.push_back(s.latency_ns());
  }
  const lat::Summary sm = lat::summarize(ns);
  const auto ms = [](std::int64_t v) { return static_cast<double>(v) * 1e-6; };
  state.counters["steps"] = static_cast<double>(steps.size());
  state.counters["p50_ms"] = ms(sm.p50_ns);
  state.counters["p95_ms"] = ms(sm.p95_ns);
  state.counters["p99_ms"] = ms(sm.p99_ns);
  state.counters["p99_9_ms"] = ms(sm.p999_ns);
  state.counters["max_ms"] = ms(sm.max_ns);
  state.counters["missed"] = missed;
  state.counters["fail_open"] = fail_open;
  if (rc != 0) state.SkipWithError(("step test exit code " + std::to_string(rc)).c_str());
}

BENCHMARK_CAPTURE(BM_StepTest, idle, false, false)->Iterations(1)->Unit(benchmark::kSecond);
BENCHMARK_CAPTURE(BM_StepTest, cpu_hog, true, false)->Iterations(1)->Unit(benchmark::kSecond);
BENCHMARK_CAPTURE(BM_StepTest, cpu_hog_rt, true, true)->Iterations(1)->Unit(benchmark::kSecond);

}  // namespace

BENCHMARK_MAIN();
