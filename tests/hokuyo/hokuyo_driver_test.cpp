// HokuyoDriver against the in-process emulator through real sockets on 127.0.0.1: handshake and
// streaming, split replies, corrupted replies, disconnect and reconnect, stall, device error
// status, connect errors, time stamps against the emulator's truth. Every wait is bounded.
#include "safetrack/drivers/hokuyo/hokuyo_driver.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "alloc_counter.hpp"
#include "safetrack/tools/hokuyo_emulator.hpp"

namespace safetrack::drivers::hokuyo {
namespace {

using tools::hokuyo::EmulatedModel;
using tools::hokuyo::EmulatorOptions;
using tools::hokuyo::HokuyoEmulator;
using Status = AcquireResult::Status;

MonoTimeNs mono_now() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<MonoTimeNs>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

HokuyoParams test_params(std::uint16_t port) {
  HokuyoParams p;
  p.host = "127.0.0.1";
  p.port = port;
  p.connect_timeout_s = 0.5;
  p.reply_timeout_s = 0.5;
  p.stall_timeout_s = 0.2;
  p.backoff_initial_s = 0.05;
  p.backoff_max_s = 0.4;
  return p;
}

std::unique_ptr<HokuyoEmulator> start_emulator(EmulatorOptions o) {
  o.port = 0;
  o.scenario = "static_only";
  auto e = HokuyoEmulator::create(o);
  EXPECT_TRUE(e) << (e ? "" : e.error());
  if (!e) return nullptr;
  (*e)->start();
  return std::move(*e);
}

/// Calls acquire() every 5 ms like a sensor thread, recording results, until `done` or timeout.
struct Runner {
  explicit Runner(HokuyoDriver& d) : driver(d) {}
  HokuyoDriver& driver;
  std::vector<ObstaclePoint> slot = std::vector<ObstaclePoint>(2048);
  std::vector<AcquireResult> results;
  std::int64_t max_call_ns{0};
  std::function<void(const AcquireResult&)> on_result;

  bool run(std::chrono::milliseconds timeout, const std::function<bool()>& done) {
    const MonoTimeNs end = mono_now() + static_cast<MonoTimeNs>(timeout.count()) * 1'000'000;
    while (mono_now() < end) {
      const MonoTimeNs t0 = mono_now();
      const AcquireResult r = driver.acquire(t0, slot);
      max_call_ns = std::max(max_call_ns, mono_now() - t0);
      results.push_back(r);
      if (on_result) on_result(r);
      if (done()) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    return false;
  }
  std::size_t count(Status s) const {
    return static_cast<std::size_t>(std::count_if(
        results.begin(), results.end(), [s](const AcquireResult& r) { return r.status == s; }));
  }
};

// Connect, QT, VV, PP, II, TM, BM, MD, then a steady 40 Hz stream of preprocessed batches with
// the device's own geometry, stamps increasing, and acquire() never blocking.
TEST(HokuyoDriver, HandshakeAndStreaming) {
  auto emu = start_emulator({});
  ASSERT_TRUE(emu);
  HokuyoDriver driver(test_params(emu->port()), SensorMount{});
  Runner run{driver};
  ASSERT_TRUE(
      run.run(std::chrono::seconds(3), [&] { return driver.state() == HokuyoState::kStreaming; }))
      << to_string(driver.state()) << " / " << to_string(driver.last_fault());
  EXPECT_EQ(driver.sensor_parameters().model.view(), "UTM-30LX-EW");
  EXPECT_EQ(driver.sensor_parameters().ares, 1440U);
  EXPECT_EQ(driver.version().protocol.view(), "SCIP 2.0");
  EXPECT_EQ(driver.sensor_state().status.view(), "Sensor works well.");

  const std::size_t before = run.count(Status::kBatch);
  MonoTimeNs last_stamp = 0;
  bool increasing = true;
  run.on_result = [&](const AcquireResult& r) {
    if (r.status != Status::kBatch) return;
    increasing = increasing && r.stamp_ns > last_stamp;
    last_stamp = r.stamp_ns;
    EXPECT_GT(r.point_count, 100U);
  };
  (void)run.run(std::chrono::seconds(1), [] { return false; });
  const std::size_t batches = run.count(Status::kBatch) - before;
  EXPECT_GE(batches, 30U);  // 40 Hz
  EXPECT_LE(batches, 41U);
  EXPECT_TRUE(increasing);
  EXPECT_EQ(run.count(Status::kFault), 0U);
  EXPECT_EQ(driver.last_scan().values, 1081U);
  EXPECT_EQ(driver.hokuyo_counters().malformed_replies, 0U);
  EXPECT_EQ(driver.hokuyo_counters().streams_started, 1U);
  EXPECT_EQ(driver.counters().batches, run.count(Status::kBatch));
  EXPECT_LT(run.max_call_ns, 20'000'000) << "acquire() took " << run.max_call_ns << " ns";
}

// Scans that arrive in one socket read are delivered one per acquire(), oldest first, each with
// its own stamps (device stamp, first beam) and the receive stamp of that read;
// has_buffered_scan() says another is waiting. (Until issue 12 a call kept only the newest scan
// of its read and counted the others as superseded.)
TEST(HokuyoDriver, ScansOfOneReadDeliveredOnePerCallInOrder) {
  auto emu = start_emulator({});  // UTM-30LX-EW, 40 Hz
  ASSERT_TRUE(emu);
  HokuyoDriver driver(test_params(emu->port()), SensorMount{});
  Runner run{driver};
  ASSERT_TRUE(run.run(std::chrono::seconds(3), [&] { return run.count(Status::kBatch) >= 3; }))
      << to_string(driver.state()) << " / " << to_string(driver.last_fault());
  std::vector<ObstaclePoint> slot(2048);
  struct Delivered {
    std::uint32_t device_ms;
    MonoTimeNs stamp_ns;
    MonoTimeNs received_ns;
  };
  std::vector<Delivered> delivered;
  int reads_with_several = 0;
  for (int attempt = 0; attempt < 20 && reads_with_several < 3; ++attempt) {
    // Not reading for a while lets several scans queue in the socket (stall_timeout_s 0.2 s).
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    const std::size_t first = delivered.size();
    bool more = true;
    while (more) {
      const AcquireResult r = driver.acquire(mono_now(), slot);
      more = driver.has_buffered_scan();
      if (r.status != Status::kBatch) continue;
      EXPECT_EQ(r.received_ns, driver.last_scan().received_ns);
      delivered.push_back({driver.last_scan().device_stamp_ms, r.stamp_ns, r.received_ns});
    }
    for (std::size_t k = first + 1; k < delivered.size(); ++k) {
      if (delivered[k].received_ns == delivered[k - 1].received_ns) {
        ++reads_with_several;
        break;
      }
    }
  }
  EXPECT_GE(reads_with_several, 3) << "scans never queued: the test saw no read of several";
  ASSERT_GT(delivered.size(), 6U);
  for (std::size_t k = 1; k < delivered.size(); ++k) {
    // In order and none skipped: consecutive device stamps one 25 ms scan period apart.
    const std::uint32_t step = (delivered[k].device_ms - delivered[k - 1].device_ms) & 0xFFFFFFU;
    EXPECT_GE(step, 20U) << k;
    EXPECT_LE(step, 30U) << k;
    EXPECT_GT(delivered[k].stamp_ns, delivered[k - 1].stamp_ns) << k;
    EXPECT_GE(delivered[k].received_ns, delivered[k - 1].received_ns) << k;
    EXPECT_GT(delivered[k].received_ns, 0);
  }
  EXPECT_EQ(driver.hokuyo_counters().scans_superseded, 0U);
  EXPECT_EQ(run.count(Status::kFault), 0U);
  const DriverCounters dc = driver.counters();
  EXPECT_EQ(dc.telegrams, dc.batches);  // every scan received was delivered
  EXPECT_EQ(dc.dropped_superseded, 0U);
  EXPECT_EQ(dc.faults, 0U);
  EXPECT_GE(driver.wait_fd(), 0);
}

// The UST-10LX model: its own PP values reach the driver.
TEST(HokuyoDriver, StreamsFromUst10lx) {
  EmulatorOptions o;
  o.model = EmulatedModel::kUst10lx;
  auto emu = start_emulator(o);
  ASSERT_TRUE(emu);
  HokuyoDriver driver(test_params(emu->port()), SensorMount{});
  Runner run{driver};
  ASSERT_TRUE(run.run(std::chrono::seconds(3), [&] { return run.count(Status::kBatch) >= 5; }));
  EXPECT_EQ(driver.sensor_parameters().model.view(), "UST-10LX");
  EXPECT_EQ(driver.sensor_parameters().dmax_mm, 30000U);
}

// ME streaming: range and intensity per step.
TEST(HokuyoDriver, StreamsIntensitiesWithMe) {
  auto emu = start_emulator({});
  ASSERT_TRUE(emu);
  HokuyoParams p = test_params(emu->port());
  p.intensities = true;
  p.cluster = 2;
  HokuyoDriver driver(p, SensorMount{});
  Runner run{driver};
  ASSERT_TRUE(run.run(std::chrono::seconds(3), [&] { return run.count(Status::kBatch) >= 5; }));
  EXPECT_EQ(driver.last_scan().values, 541U);
  EXPECT_EQ(driver.hokuyo_counters().malformed_replies, 0U);
}

// Replies cut into pieces of 1..600 bytes, sent 1 ms apart, are reassembled.
TEST(HokuyoDriver, ReassemblesSplitReplies) {
  EmulatorOptions o;
  o.split_writes = true;
  auto emu = start_emulator(o);
  ASSERT_TRUE(emu);
  HokuyoDriver driver(test_params(emu->port()), SensorMount{});
  Runner run{driver};
  ASSERT_TRUE(run.run(std::chrono::seconds(4), [&] { return run.count(Status::kBatch) >= 20; }));
  EXPECT_GT(emu->stats().write_chunks, 100U);
  EXPECT_EQ(driver.hokuyo_counters().malformed_replies, 0U);
  EXPECT_EQ(run.count(Status::kFault), 0U);
}

// A scan with a bad checksum is counted and skipped; the stream goes on without a fault.
TEST(HokuyoDriver, CountsAndSkipsCorruptedReplies) {
  EmulatorOptions o;
  o.corrupt_every = 4;
  auto emu = start_emulator(o);
  ASSERT_TRUE(emu);
  HokuyoDriver driver(test_params(emu->port()), SensorMount{});
  Runner run{driver};
  ASSERT_TRUE(run.run(std::chrono::seconds(4),
                      [&] { return driver.hokuyo_counters().checksum_errors >= 5; }));
  const HokuyoCounters& c = driver.hokuyo_counters();
  EXPECT_EQ(c.malformed_replies, c.checksum_errors);
  EXPECT_EQ(driver.counters().malformed, c.malformed_replies);
  EXPECT_GE(c.scans, 3 * c.checksum_errors - 3);
  EXPECT_EQ(run.count(Status::kFault), 0U);
  EXPECT_EQ(c.streams_started, 1U);
}

// The device drops the connection: a named fault, then an automatic reconnect, and scans again.
TEST(HokuyoDriver, ReconnectsAfterDisconnect) {
  EmulatorOptions o;
  o.disconnect_after_s = 1.0;
  auto emu = start_emulator(o);
  ASSERT_TRUE(emu);
  HokuyoDriver driver(test_params(emu->port()), SensorMount{});
  Runner run{driver};
  ASSERT_TRUE(run.run(std::chrono::seconds(3), [&] {
    return driver.hokuyo_counters().fault_count(HokuyoFault::kPeerClosed) >= 1;
  }));
  EXPECT_EQ(driver.last_fault_state(), HokuyoState::kStreaming);
  const std::uint64_t scans_before = driver.hokuyo_counters().scans;
  ASSERT_TRUE(run.run(std::chrono::seconds(3), [&] {
    return driver.state() == HokuyoState::kStreaming &&
           driver.hokuyo_counters().scans >= scans_before + 10;
  }));
  EXPECT_EQ(driver.counters().reconnects, 1U);
  EXPECT_EQ(driver.hokuyo_counters().streams_started, 2U);
  EXPECT_EQ(emu->stats().connections, 2U);
  EXPECT_GE(run.count(Status::kFault), 1U);
}

// A device that goes silent while streaming is detected within the stall timeout (0.2 s), and
// the driver keeps trying (each start-up attempt then times out by name).
TEST(HokuyoDriver, DetectsStallWithinDeadline) {
  EmulatorOptions o;
  o.stall_after_s = 1.0;
  auto emu = start_emulator(o);
  ASSERT_TRUE(emu);
  HokuyoDriver driver(test_params(emu->port()), SensorMount{});
  Runner run{driver};
  ASSERT_TRUE(run.run(std::chrono::seconds(3), [&] { return emu->stats().stalled; }));
  const MonoTimeNs stalled_at = mono_now();
  const MonoTimeNs last_scan_rx = driver.last_scan().received_ns;
  ASSERT_TRUE(run.run(std::chrono::seconds(2), [&] {
    return driver.hokuyo_counters().fault_count(HokuyoFault::kStreamStall) >= 1;
  }));
  const double detect_s = 1e-9 * static_cast<double>(mono_now() - last_scan_rx);
  EXPECT_LT(detect_s, 0.35) << "stall detected " << detect_s << " s after the last scan";
  EXPECT_LT(1e-9 * static_cast<double>(mono_now() - stalled_at), 0.35);
  ASSERT_TRUE(run.run(std::chrono::seconds(2), [&] {
    return driver.hokuyo_counters().fault_count(HokuyoFault::kReplyTimeout) >= 1;
  }));
  EXPECT_EQ(driver.last_fault_state(), HokuyoState::kStopping);  // QT got no answer
}

// BM answered with 01 (laser malfunction): a device error with the code and command named,
// reported as kFault, and retried with backoff.
TEST(HokuyoDriver, ReportsDeviceErrorStatus) {
  EmulatorOptions o;
  o.status_error = "01";
  o.status_error_command = "BM";
  auto emu = start_emulator(o);
  ASSERT_TRUE(emu);
  HokuyoDriver driver(test_params(emu->port()), SensorMount{});
  Runner run{driver};
  ASSERT_TRUE(run.run(std::chrono::seconds(3), [&] {
    return driver.hokuyo_counters().fault_count(HokuyoFault::kDeviceError) >= 2;
  }));
  EXPECT_EQ(driver.last_fault(), HokuyoFault::kDeviceError);
  EXPECT_EQ(driver.last_fault_state(), HokuyoState::kLaserOn);
  EXPECT_EQ(driver.last_device_status().code_view(), "01");
  EXPECT_EQ(driver.last_device_status().kind, StatusKind::kHardwareFault);
  EXPECT_EQ(driver.last_device_status_command(), "BM");
  EXPECT_GE(run.count(Status::kFault), 2U);
  EXPECT_EQ(run.count(Status::kBatch), 0U);
  EXPECT_GE(driver.hokuyo_counters().device_errors, 2U);
}

/// A port on 127.0.0.1 that was free a moment ago (nothing listens on it).
std::uint16_t free_port() {
  const int s = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  EXPECT_EQ(::bind(s, reinterpret_cast<sockaddr*>(&a), sizeof(a)), 0);
  socklen_t len = sizeof(a);
  ::getsockname(s, reinterpret_cast<sockaddr*>(&a), &len);
  ::close(s);
  return ntohs(a.sin_port);
}

// Nothing listening: connection refused by name, acquire() returns at once each time.
TEST(HokuyoDriver, NamesConnectionRefused) {
  HokuyoDriver driver(test_params(free_port()), SensorMount{});
  Runner run{driver};
  ASSERT_TRUE(run.run(std::chrono::seconds(2), [&] {
    return driver.hokuyo_counters().fault_count(HokuyoFault::kConnectRefused) >= 3;
  }));
  EXPECT_EQ(driver.last_fault(), HokuyoFault::kConnectRefused);
  EXPECT_LT(run.max_call_ns, 20'000'000);
}

// An invalid host is a configuration error: no connection attempts, every call kFault.
TEST(HokuyoDriver, RejectsNonNumericHost) {
  HokuyoParams p = test_params(10940);
  p.host = "scanner.local";
  EXPECT_EQ(validate(p).error(), HokuyoConfigError::kBadHost);
  HokuyoDriver driver(p, SensorMount{});
  EXPECT_EQ(driver.state(), HokuyoState::kConfigError);
  std::vector<ObstaclePoint> slot(16);
  EXPECT_EQ(driver.acquire(mono_now(), slot).status, Status::kFault);
  EXPECT_EQ(driver.hokuyo_counters().connect_attempts, 0U);
}

// Parameter checks name the field.
TEST(HokuyoDriver, ValidatesParams) {
  HokuyoParams p = test_params(10940);
  EXPECT_TRUE(validate(p));
  p.cluster = 0;
  EXPECT_EQ(validate(p).error(), HokuyoConfigError::kBadCluster);
  p = test_params(10940);
  p.skip = 10;
  EXPECT_EQ(validate(p).error(), HokuyoConfigError::kBadSkip);
  p = test_params(10940);
  p.backoff_max_s = 0.01;
  EXPECT_EQ(validate(p).error(), HokuyoConfigError::kBadTimeout);
  EXPECT_EQ(test_params(1).max_points_per_batch(), 1081U);
}

/// An archive that records the key paths serialize() visits.
struct KeyRecorder {
  std::vector<std::string> keys;
  std::string prefix;
  template <typename T>
  void operator()(std::string_view key, T& /*field*/, const Bounds& /*bounds*/,
                  std::string_view description) {
    EXPECT_FALSE(description.empty()) << key;
    keys.push_back(prefix + std::string(key));
  }
  template <typename Sub>
  void nested(std::string_view key, Sub& sub, std::string_view /*description*/ = {}) {
    const std::string saved = prefix;
    prefix += std::string(key) + ".";
    sub.serialize(*this);
    prefix = saved;
  }
  struct ListRule {};  ///< stands in for the daemon's ListRule (passed as `{}`)
  template <typename Item>
  void list(std::string_view key, std::vector<Item>& /*items*/, const ListRule& /*rule*/,
            std::string_view /*description*/) {
    keys.push_back(prefix + std::string(key) + "[]");
  }
};

// HokuyoParams::serialize() names every field the daemon's config needs, with descriptions,
// including the nested preprocessing and clock blocks.
TEST(HokuyoDriver, ParamsSerializeEveryKey) {
  HokuyoParams p;
  KeyRecorder r;
  p.serialize(r);
  for (const char* k : {"host", "port", "intensities", "cluster", "skip", "connect_timeout_s",
                        "reply_timeout_s", "stall_timeout_s", "backoff_initial_s", "backoff_max_s",
                        "time_adjust", "time_adjust_samples", "latency_floor_s", "max_read_bytes",
                        "preprocess.min_range_m", "preprocess.max_range_m", "preprocess.masks[]",
                        "preprocess.footprint[]", "clock.window_s"}) {
    EXPECT_NE(std::find(r.keys.begin(), r.keys.end(), k), r.keys.end()) << k;
  }
}

// The destructor sends QT: the device is left with its laser off.
TEST(HokuyoDriver, SendsQtOnShutdown) {
  auto emu = start_emulator({});
  ASSERT_TRUE(emu);
  {
    HokuyoDriver driver(test_params(emu->port()), SensorMount{});
    Runner run{driver};
    ASSERT_TRUE(run.run(std::chrono::seconds(3), [&] { return run.count(Status::kBatch) >= 2; }));
    EXPECT_EQ(emu->stats().quits, 1U);  // the handshake's QT
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(1);
  while (emu->stats().quits < 2 && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  EXPECT_EQ(emu->stats().quits, 2U);
}

// Streaming allocates nothing: acquire() with a scan to deliver makes no heap allocation.
TEST(HokuyoDriver, AcquireDoesNotAllocateWhileStreaming) {
  auto emu = start_emulator({});
  ASSERT_TRUE(emu);
  HokuyoDriver driver(test_params(emu->port()), SensorMount{});
  Runner run{driver};
  ASSERT_TRUE(run.run(std::chrono::seconds(3), [&] { return run.count(Status::kBatch) >= 3; }));
  std::vector<ObstaclePoint> slot(2048);
  std::size_t batches = 0;
  std::size_t allocations = 0;
  const MonoTimeNs end = mono_now() + 500'000'000;
  while (mono_now() < end) {
    test::AllocationCounter counter;
    const AcquireResult r = driver.acquire(mono_now(), slot);
    allocations += counter.allocations();
    if (r.status == Status::kBatch) ++batches;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  EXPECT_GE(batches, 10U);
  EXPECT_EQ(allocations, 0U);
}

struct StampErrors {
  std::vector<double> abs_ms;
  double signed_sum_ms{0.0};
  double max_abs() const {
    return abs_ms.empty() ? 0.0 : *std::max_element(abs_ms.begin(), abs_ms.end());
  }
  double mean_signed() const {
    return abs_ms.empty() ? 0.0 : signed_sum_ms / static_cast<double>(abs_ms.size());
  }
  double percentile(double q) const {
    if (abs_ms.empty()) return 0.0;
    std::vector<double> v = abs_ms;
    std::sort(v.begin(), v.end());
    return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1))];
  }
};

/// Streams for `duration` and compares every batch stamp with the emulator's truth.
StampErrors measure_stamps(HokuyoEmulator& emu, HokuyoDriver& driver,
                           std::chrono::milliseconds duration, std::uint64_t* warps = nullptr) {
  Runner run{driver};
  EXPECT_TRUE(run.run(std::chrono::seconds(3), [&] { return run.count(Status::kBatch) >= 1; }));
  StampErrors e;
  run.on_result = [&](const AcquireResult& r) {
    if (r.status != Status::kBatch) return;
    const auto truth = emu.true_first_beam_ns(driver.last_scan().device_stamp_ms);
    if (!truth) return;
    const double err = 1e-6 * static_cast<double>(r.stamp_ns - *truth);
    e.abs_ms.push_back(std::abs(err));
    e.signed_sum_ms += err;
  };
  (void)run.run(duration, [] { return false; });
  if (warps != nullptr) *warps = driver.hokuyo_counters().clock_warps;
  return e;
}

// The 24-bit device clock wraps 1.5 s into the run: stamps stay right, no warp is reported.
TEST(HokuyoDriver, ClockWrapAroundIsSeamless) {
  EmulatorOptions o;
  o.clock_start_ms = 16777216.0 - 1500.0;
  auto emu = start_emulator(o);
  ASSERT_TRUE(emu);
  HokuyoDriver driver(test_params(emu->port()), SensorMount{});
  std::uint64_t warps = 0;
  const StampErrors e = measure_stamps(*emu, driver, std::chrono::milliseconds(2500), &warps);
  ASSERT_GE(e.abs_ms.size(), 50U);
  EXPECT_EQ(warps, 0U);
  EXPECT_GE(driver.clock_status().wraps, 1U);
  EXPECT_LT(e.max_abs(), 2.0);
}

// The time stamp error against the emulator's truth, with a drifting device clock (printed for
// docs/drivers/hokuyo.md). Bounds: the device's 1 ms resolution plus loopback and scheduling.
// SAFETRACK_HOKUYO_STAMP_SECONDS=N runs N s per case over four clock phases (the measurement of
// the docs); by default one phase, 4 s.
TEST(HokuyoDriver, StampErrorAgainstTruth) {
  const char* env = std::getenv("SAFETRACK_HOKUYO_STAMP_SECONDS");
  const double seconds = env != nullptr ? std::atof(env) : 4.0;
  const std::vector<double> phases =
      env != nullptr ? std::vector<double>{0.05, 0.3, 0.55, 0.8} : std::vector<double>{0.789};
  for (const double phase : phases) {
    for (const bool tm : {true, false}) {
      EmulatorOptions o;
      o.clock_start_ms = 123456.0 + phase;
      o.clock_drift_ppm = 50.0;
      auto emu = start_emulator(o);
      ASSERT_TRUE(emu);
      HokuyoParams p = test_params(emu->port());
      p.time_adjust = tm;
      p.latency_floor_s = tm ? 0.0 : o.processing_delay_s;  // the model, told the truth
      HokuyoDriver driver(p, SensorMount{});
      const StampErrors e = measure_stamps(
          *emu, driver, std::chrono::milliseconds(static_cast<int>(seconds * 1000.0)));
      ASSERT_GE(e.abs_ms.size(), static_cast<std::size_t>(seconds * 25.0));
      std::printf(
          "[ stamps ] phase %.2f ms, TM seed %s: n=%zu mean %+.3f ms, |err| p50 %.3f p95 %.3f "
          "max %.3f ms, seed width %.3f ms, latency floor %.3f ms, drift %.1f ppm\n",
          phase, tm ? "on " : "off", e.abs_ms.size(), e.mean_signed(), e.percentile(0.5),
          e.percentile(0.95), e.max_abs(), 1e-6 * static_cast<double>(driver.clock_seed_width_ns()),
          1e-6 * static_cast<double>(driver.clock_latency_ns()), driver.clock_status().drift_ppm);
      EXPECT_LT(e.percentile(0.95), 1.5);
      EXPECT_LT(e.max_abs(), 3.0);
    }
  }
}

// ------------------------------------------------------------------------------------------
// The condition every result reports (issue 11, items 5 and 12): each way down has its name.

/// Runs the driver against `o` until a result reports `fault`; returns that result.
std::optional<AcquireResult> run_until_reported(const EmulatorOptions& o, SensorFault fault,
                                                HokuyoParams* params = nullptr) {
  auto emu = start_emulator(o);
  if (!emu) return std::nullopt;
  HokuyoParams p = params != nullptr ? *params : test_params(0);
  p.port = emu->port();
  HokuyoDriver driver(p, SensorMount{});
  Runner run{driver};
  if (!run.run(std::chrono::seconds(4), [&] { return run.results.back().fault == fault; })) {
    ADD_FAILURE() << "no " << to_string(fault) << "; last fault " << to_string(driver.last_fault())
                  << ", reported " << to_string(driver.sensor_fault());
    return std::nullopt;
  }
  return run.results.back();
}

// A covered or dazzled scanner: fresh scans whose every step is an error code. The batches
// still come, so only the condition can tell that its sector is unseen, not empty.
TEST(HokuyoCondition, BlindedScannerIsBlind) {
  EmulatorOptions o;
  o.blinded = true;
  const auto r = run_until_reported(o, SensorFault::kTooFewReturns);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->condition, SensorCondition::kBlind);
  EXPECT_EQ(r->status, Status::kBatch);
  EXPECT_EQ(r->point_count, 0U);
}

TEST(HokuyoCondition, BlockedNearFieldIsBlind) {
  EmulatorOptions o;
  o.near_field_blocked = true;
  const auto r = run_until_reported(o, SensorFault::kNearFieldBlocked);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->condition, SensorCondition::kBlind);
}

// A hardware fault status in place of the scans (50..97): the device's own error, with its code.
TEST(HokuyoCondition, HardwareFaultStatusWhileStreamingIsNamed) {
  EmulatorOptions o;
  o.scan_status = "50";
  const auto r = run_until_reported(o, SensorFault::kDeviceStatus);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->condition, SensorCondition::kFaulted);
  EXPECT_EQ(r->fault_detail, (std::uint32_t{'5'} << 8) | '0');
}

// BM 01 (laser malfunction) is the device's state; 0E (unknown command) is a refused command.
TEST(HokuyoCondition, StartupStatusCodesAreNamed) {
  EmulatorOptions o;
  o.status_error = "01";
  o.status_error_command = "BM";
  const auto laser = run_until_reported(o, SensorFault::kDeviceStatus);
  ASSERT_TRUE(laser);
  EXPECT_EQ(laser->fault_detail, (std::uint32_t{'0'} << 8) | '1');
  o.status_error = "0E";
  o.status_error_command = "PP";
  ASSERT_TRUE(run_until_reported(o, SensorFault::kDeviceError));
}

// Another maker's device on the port (VV vendor), or another model than configured (PP MODL),
// is refused before its data is read as ranges.
TEST(HokuyoCondition, WrongIdentityRefused) {
  EmulatorOptions o;
  o.vendor = "SICK AG";
  const auto vendor = run_until_reported(o, SensorFault::kWrongIdentity);
  ASSERT_TRUE(vendor);
  EXPECT_EQ(vendor->condition, SensorCondition::kFaulted);
  EXPECT_NE(vendor->status, Status::kBatch);

  HokuyoParams p = test_params(0);
  p.expected_model = "UST-10LX";
  ASSERT_TRUE(run_until_reported(EmulatorOptions{}, SensorFault::kWrongIdentity, &p));
  // The right model streams.
  EmulatorOptions ust;
  ust.model = EmulatedModel::kUst10lx;
  const auto ok = run_until_reported(ust, SensorFault::kNone, &p);
  ASSERT_TRUE(ok);
}

// Connection refused is named in every result while the driver backs off.
TEST(HokuyoCondition, RefusedStaysNamedThroughTheBackoff) {
  HokuyoDriver driver(test_params(free_port()), SensorMount{});
  Runner run{driver};
  (void)run.run(std::chrono::milliseconds(300), [] { return false; });
  ASSERT_FALSE(run.results.empty());
  for (const AcquireResult& r : run.results) {
    EXPECT_EQ(r.fault, SensorFault::kConnectionRefused);
    EXPECT_EQ(r.condition, SensorCondition::kFaulted);
  }
  EXPECT_GT(run.count(Status::kNoData), 0U);
}

// A stall is "no data", and the next streaming session clears it.
TEST(HokuyoCondition, StallIsNoDataUntilScansResume) {
  EmulatorOptions o;
  o.stall_after_s = 0.5;
  o.stall_for_s = 0.5;
  auto emu = start_emulator(o);
  ASSERT_TRUE(emu);
  HokuyoDriver driver(test_params(emu->port()), SensorMount{});
  Runner run{driver};
  ASSERT_TRUE(run.run(std::chrono::seconds(3),
                      [&] { return run.results.back().fault == SensorFault::kNoData; }));
  ASSERT_TRUE(run.run(std::chrono::seconds(4), [&] {
    return run.results.back().status == Status::kBatch &&
           run.results.back().fault == SensorFault::kNone;
  }));
  EXPECT_EQ(run.results.back().condition, SensorCondition::kOk);
}

}  // namespace
}  // namespace safetrack::drivers::hokuyo
