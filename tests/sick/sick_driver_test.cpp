// SickDriver against the emulator through real sockets on 127.0.0.1 (emulator in-process on a
// thread): start-up and streaming in both encodings, split telegrams, corrupted telegrams, a
// dropped connection and the automatic reconnect, a stall, a device error answer, named start-up
// failures, the clock estimate against the emulator's ground truth, no allocation in acquire().
// Every wait is bounded.
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <map>
#include <thread>
#include <vector>

#include "alloc_counter.hpp"
#include "safetrack/drivers/sick/sick_driver.hpp"
#include "sick_emulator.hpp"

namespace safetrack::drivers::sick {
namespace {

using tools::SickEmulator;
using tools::SickEmulatorOptions;
using Status = AcquireResult::Status;

MonoTimeNs mono_now() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<MonoTimeNs>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

/// The emulator serving on its own thread for the lifetime of the object.
class EmulatorThread {
 public:
  explicit EmulatorThread(SickEmulatorOptions o) {
    auto e = SickEmulator::create(o);
    if (!e) {
      ADD_FAILURE() << e.error();
      return;
    }
    emu_ = std::move(e.value());
    thread_ = std::thread([this] { emu_->run(stop_); });
  }
  ~EmulatorThread() {
    stop_.store(true);
    if (thread_.joinable()) thread_.join();
  }
  std::uint16_t port() const { return emu_ ? emu_->port() : 0; }
  SickEmulator& emu() { return *emu_; }

 private:
  std::unique_ptr<SickEmulator> emu_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

SickEmulatorOptions emulator_options(Encoding enc = Encoding::kColaB) {
  SickEmulatorOptions o;
  o.encoding = enc;
  o.rate_hz = 50.0;
  o.beams = 811;
  o.fov_deg = 270.0;
  o.duration_s = 60.0;  // bound, whatever happens
  return o;
}

SickParams driver_params(std::uint16_t port, Encoding enc = Encoding::kColaB) {
  SickParams p;
  p.host = "127.0.0.1";
  p.port = port;
  p.protocol = enc == Encoding::kColaA ? SickProtocol::kColaA : SickProtocol::kColaB;
  p.connect_timeout_s = 1.0;
  p.answer_timeout_s = 0.5;
  p.first_scan_timeout_s = 1.0;
  p.scan_timeout_s = 0.5;
  p.reconnect_min_s = 0.05;
  p.reconnect_max_s = 0.4;
  return p;
}

/// The sensor thread, simulated: acquire() every 5 ms until `done` or the timeout.
struct DriverRun {
  std::vector<AcquireResult> results;
  std::map<Status, int> by_status;
  bool done{false};
};
DriverRun run_driver(SickDriver& d,
                     const std::function<bool(const SickDriver&, const DriverRun&)>& done,
                     double timeout_s, std::vector<ObstaclePoint>* points = nullptr) {
  DriverRun run;
  std::vector<ObstaclePoint> slot(4000);
  const MonoTimeNs end = mono_now() + static_cast<MonoTimeNs>(timeout_s * 1e9);
  while (mono_now() < end) {
    const AcquireResult r = d.acquire(mono_now(), slot);
    run.results.push_back(r);
    ++run.by_status[r.status];
    if (r.status == Status::kBatch && points != nullptr) {
      points->assign(slot.begin(), slot.begin() + r.point_count);
    }
    if (done(d, run)) {
      run.done = true;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return run;
}

auto batches_at_least(int n) {
  return [n](const SickDriver&, const DriverRun& r) {
    const auto it = r.by_status.find(Status::kBatch);
    return it != r.by_status.end() && it->second >= n;
  };
}

// Start-up sequence and streaming in CoLa-B: output range read, scans preprocessed into the slot
// in the base frame, counters clean.
TEST(SickDriverEmulator, HandshakeAndStreamingColaB) {
  EmulatorThread emu(emulator_options());
  SickDriver d(driver_params(emu.port()), SensorMount{0.3, 0.0, 0.2, 0.0});
  std::vector<ObstaclePoint> points;
  const DriverRun run = run_driver(d, batches_at_least(20), 5.0, &points);
  ASSERT_TRUE(run.done) << to_string(d.last_fault().fault);
  EXPECT_EQ(d.state(), SickState::kStreaming);
  const SickCounters c = d.sick_counters();
  EXPECT_EQ(c.connects, 1U);
  EXPECT_EQ(c.sessions, 1U);
  EXPECT_EQ(c.faults, 0U);
  EXPECT_EQ(c.malformed, 0U);
  EXPECT_EQ(c.bad_checksums, 0U);
  EXPECT_EQ(c.garbage_bytes, 0U);
  EXPECT_GE(c.batches, 20U);
  ASSERT_TRUE(d.output_range().has_value());
  EXPECT_EQ(d.output_range()->sectors[0].start_1e4deg, -450000);
  EXPECT_EQ(d.output_range()->sectors[0].resolution_1e4deg, 3333U);
  EXPECT_EQ(d.last_scan().beams, 811U);
  EXPECT_GT(points.size(), 50U);  // the walk_around world has walls and furniture in range
  for (const ObstaclePoint& p : points) {
    EXPECT_LT(std::hypot(p.x_m - 0.3F, p.y_m), 20.5F);
    EXPECT_FLOAT_EQ(p.z_m, 0.2F);
  }
  // Stamps strictly increase by about one period (50 Hz).
  MonoTimeNs prev = 0;
  for (const AcquireResult& r : run.results) {
    if (r.status != Status::kBatch) continue;
    if (prev != 0) {
      EXPECT_GT(r.stamp_ns, prev);
    }
    prev = r.stamp_ns;
  }
  const DriverCounters dc = d.counters();
  EXPECT_EQ(dc.batches, c.batches);
  EXPECT_EQ(dc.reconnects, 0U);
}

// The same in CoLa-A, with a device name containing spaces in every scan.
TEST(SickDriverEmulator, HandshakeAndStreamingColaA) {
  auto o = emulator_options(Encoding::kColaA);
  o.device_name = "front left TiM";
  o.model = tools::EmulatedModel::kLms1xx;  // 8-bit RSSI channel
  EmulatorThread emu(o);
  SickDriver d(driver_params(emu.port(), Encoding::kColaA), SensorMount{});
  const DriverRun run = run_driver(d, batches_at_least(10), 5.0);
  ASSERT_TRUE(run.done) << to_string(d.last_fault().fault);
  EXPECT_EQ(d.sick_counters().malformed, 0U);
  EXPECT_EQ(d.sick_counters().faults, 0U);
  EXPECT_EQ(d.last_scan().beams, 811U);
}

// Telegrams written in three pieces each are reassembled: no loss, nothing malformed.
TEST(SickDriverEmulator, SplitTelegramsReassembled) {
  auto o = emulator_options();
  o.split_writes = true;
  EmulatorThread emu(o);
  SickDriver d(driver_params(emu.port()), SensorMount{});
  const DriverRun run = run_driver(d, batches_at_least(15), 5.0);
  ASSERT_TRUE(run.done);
  EXPECT_EQ(d.sick_counters().malformed, 0U);
  EXPECT_EQ(d.sick_counters().bad_checksums, 0U);
  EXPECT_EQ(d.sick_counters().scan_counter_gaps, 0U);
}

// Every 4th scan corrupted (bad checksum plus garbage bytes): each is counted and skipped, the
// stream goes on without a reconnect; the scan-counter gap shows the loss.
TEST(SickDriverEmulator, CorruptedTelegramsCountedAndSkipped) {
  auto o = emulator_options();
  o.corrupt_every = 4;
  EmulatorThread emu(o);
  SickDriver d(driver_params(emu.port()), SensorMount{});
  const DriverRun run = run_driver(
      d,
      [](const SickDriver& dr, const DriverRun&) { return dr.sick_counters().bad_checksums >= 3; },
      5.0);
  ASSERT_TRUE(run.done);
  const SickCounters c = d.sick_counters();
  EXPECT_GT(c.garbage_bytes, 0U);
  EXPECT_GE(c.scan_counter_gaps, 2U);
  EXPECT_EQ(c.reconnects, 0U);
  EXPECT_EQ(c.sessions, 1U);
  EXPECT_GT(c.batches, 5U);
}

// CoLa-A has no checksum: a corrupted token makes the telegram malformed; counted and skipped.
TEST(SickDriverEmulator, CorruptedColaATelegramsMalformed) {
  auto o = emulator_options(Encoding::kColaA);
  o.corrupt_every = 3;
  EmulatorThread emu(o);
  SickDriver d(driver_params(emu.port(), Encoding::kColaA), SensorMount{});
  const DriverRun run = run_driver(
      d, [](const SickDriver& dr, const DriverRun&) { return dr.sick_counters().malformed >= 3; },
      5.0);
  ASSERT_TRUE(run.done);
  EXPECT_EQ(d.sick_counters().reconnects, 0U);
  EXPECT_GT(d.sick_counters().batches, 3U);
}

// A device whose every scan is damaged (bad checksum): after max_bad_telegrams in a row the
// driver gives up on the connection (kGarbage, a kFault) and reconnects with its backoff.
TEST(SickDriverEmulator, PersistentGarbageReconnects) {
  auto o = emulator_options();
  o.corrupt_every = 1;
  EmulatorThread emu(o);
  auto p = driver_params(emu.port());
  p.max_bad_telegrams = 3;
  SickDriver d(p, SensorMount{});
  const DriverRun run = run_driver(
      d, [](const SickDriver& dr, const DriverRun&) { return dr.sick_counters().reconnects >= 2; },
      5.0);
  ASSERT_TRUE(run.done) << to_string(d.last_fault().fault);
  EXPECT_EQ(d.last_fault().fault, SickFault::kGarbage);
  EXPECT_GE(run.by_status.at(Status::kFault), 2);
  EXPECT_EQ(run.by_status.count(Status::kBatch), 0U);
  EXPECT_GE(d.counters().malformed, 3U);
}

// The device drops the connection: the fault is counted, then the driver reconnects by itself and
// scans resume in a second session.
TEST(SickDriverEmulator, DisconnectThenAutomaticReconnect) {
  auto o = emulator_options();
  o.disconnect_after_s = 0.4;
  EmulatorThread emu(o);
  SickDriver d(driver_params(emu.port()), SensorMount{});
  std::uint64_t batches_before = 0;
  const DriverRun run = run_driver(
      d,
      [&](const SickDriver& dr, const DriverRun&) {
        const SickCounters c = dr.sick_counters();
        if (c.sessions == 1) batches_before = c.batches;
        return c.sessions >= 2 && c.batches >= batches_before + 10;
      },
      8.0);
  ASSERT_TRUE(run.done) << to_string(d.last_fault().fault);
  const SickCounters c = d.sick_counters();
  EXPECT_GE(c.reconnects, 1U);
  EXPECT_GE(c.disconnects, 1U);
  // The drop is always counted as a fault; the call that saw it may still return kBatch when it
  // parsed a scan before the close (the newest scan is delivered), so don't require kFault.
  EXPECT_GE(d.counters().faults, 1U);
  EXPECT_EQ(d.last_fault().fault, SickFault::kConnectionClosed);
  EXPECT_EQ(d.last_fault().state, SickState::kStreaming);
  EXPECT_EQ(emu.emu().stats().disconnects_injected, 1U);
  EXPECT_EQ(d.state(), SickState::kStreaming);
}

// The device goes silent: within scan_timeout the driver counts a stall, returns kNoData (not a
// fault by itself), reconnects, and the next session streams again.
TEST(SickDriverEmulator, StallDetectedThenRecovered) {
  auto o = emulator_options();
  o.stall_after_s = 0.4;
  EmulatorThread emu(o);
  SickDriver d(driver_params(emu.port()), SensorMount{});
  bool saw_stall_call = false;
  std::uint64_t stalls_seen = 0;
  const DriverRun run = run_driver(
      d,
      [&](const SickDriver& dr, const DriverRun& r) {
        const SickCounters c = dr.sick_counters();
        if (c.stalls > stalls_seen) {
          stalls_seen = c.stalls;
          saw_stall_call = r.results.back().status == Status::kNoData;
        }
        return c.stalls >= 1 && c.sessions >= 2 && dr.last_scan().scan_counter > 0 &&
               dr.state() == SickState::kStreaming && c.batches >= 30;
      },
      8.0);
  ASSERT_TRUE(run.done) << to_string(d.last_fault().fault);
  EXPECT_TRUE(saw_stall_call);
  EXPECT_EQ(d.last_fault().fault, SickFault::kStall);
  EXPECT_EQ(d.sick_counters().stalls, 1U);
  EXPECT_EQ(emu.emu().stats().stalls_injected, 1U);
}

// The device answers the login with sFA: a kFault with the named device error; the driver keeps
// retrying with its (bounded) backoff and never streams.
TEST(SickDriverEmulator, DeviceErrorReported) {
  auto o = emulator_options();
  o.wrong_answers = true;
  EmulatorThread emu(o);
  SickDriver d(driver_params(emu.port()), SensorMount{});
  const DriverRun run = run_driver(
      d,
      [](const SickDriver& dr, const DriverRun&) { return dr.sick_counters().device_errors >= 3; },
      5.0);
  ASSERT_TRUE(run.done);
  EXPECT_EQ(d.last_fault().fault, SickFault::kDeviceError);
  EXPECT_EQ(d.last_fault().state, SickState::kLogin);
  EXPECT_EQ(d.last_fault().device_error.error, SopasError::kMethodAccessDenied);
  EXPECT_GE(run.by_status.at(Status::kFault), 3);
  EXPECT_EQ(run.by_status.count(Status::kBatch), 0U);
  EXPECT_EQ(d.sick_counters().sessions, 0U);
}

/// A TCP port on 127.0.0.1 nobody listens on.
std::uint16_t closed_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
  socklen_t len = sizeof a;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  ::close(fd);
  return ntohs(a.sin_port);
}

// Nothing listens: a named kConnectRefused, a kFault per attempt, attempts spaced by the
// doubling backoff (bounded by reconnect_max_s), and acquire() always returns at once.
TEST(SickDriverEmulator, ConnectionRefusedNamedAndBackedOff) {
  auto p = driver_params(closed_port());
  p.reconnect_min_s = 0.05;
  p.reconnect_max_s = 0.2;
  SickDriver d(p, SensorMount{});
  MonoTimeNs worst = 0;
  const MonoTimeNs end = mono_now() + 1'000'000'000;
  std::vector<ObstaclePoint> slot(10);
  int faults = 0;
  while (mono_now() < end) {
    const MonoTimeNs t = mono_now();
    if (d.acquire(t, slot).status == Status::kFault) ++faults;
    worst = std::max(worst, mono_now() - t);
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  EXPECT_EQ(d.last_fault().fault, SickFault::kConnectRefused);
  const auto attempts = d.sick_counters().connect_attempts;
  // 0.05 + 0.1 + 0.2 + 0.2 + ... within one second: 5 to 8 attempts.
  EXPECT_GE(attempts, 4U);
  EXPECT_LE(attempts, 9U);
  EXPECT_EQ(static_cast<std::uint64_t>(faults), attempts);
  EXPECT_LT(worst, 100'000'000);  // never blocks (a blocking connect would take seconds)
}

// A host name that does not resolve is a named fault too.
TEST(SickDriverEmulator, UnresolvableHostNamed) {
  auto p = driver_params(2112);
  p.host = "no-such-host.invalid";
  SickDriver d(p, SensorMount{});
  std::vector<ObstaclePoint> slot(10);
  EXPECT_EQ(d.acquire(mono_now(), slot).status, Status::kFault);
  EXPECT_EQ(d.last_fault().fault, SickFault::kResolveFailed);
}

// Speaking CoLa-B to a CoLa-A device: bytes arrive but never a CoLa-B telegram: the answer
// timeout is reported as a protocol mismatch, not as silence.
TEST(SickDriverEmulator, ProtocolMismatchNamed) {
  EmulatorThread emu(emulator_options(Encoding::kColaA));
  SickDriver d(driver_params(emu.port(), Encoding::kColaB), SensorMount{});
  const DriverRun run = run_driver(
      d, [](const SickDriver& dr, const DriverRun&) { return dr.sick_counters().faults >= 1; },
      3.0);
  ASSERT_TRUE(run.done);
  EXPECT_EQ(d.last_fault().fault, SickFault::kProtocolMismatch);
  EXPECT_EQ(d.last_fault().state, SickState::kLogin);
}

struct ClockErrors {
  std::vector<double> errors_s;
  double median() const {
    auto v = errors_s;
    std::sort(v.begin(), v.end());
    return v.empty() ? 0.0 : v[v.size() / 2];
  }
  double abs_quantile(double q) const {
    std::vector<double> v;
    for (double e : errors_s) v.push_back(std::abs(e));
    std::sort(v.begin(), v.end());
    return v.empty() ? 0.0 : v[std::min(v.size() - 1, static_cast<std::size_t>(q * v.size()))];
  }
};

/// Runs the driver for `seconds` and compares each delivered stamp with the emulator's truth.
ClockErrors measure_clock(SickEmulatorOptions o, double seconds, double skip_s) {
  EmulatorThread emu(o);
  SickDriver d(driver_params(emu.port()), SensorMount{});
  std::map<std::uint16_t, MonoTimeNs> stamps;
  const MonoTimeNs start = mono_now();
  run_driver(
      d,
      [&](const SickDriver& dr, const DriverRun& r) {
        if (r.results.back().status == Status::kBatch &&
            mono_now() - start > static_cast<MonoTimeNs>(skip_s * 1e9)) {
          stamps[dr.last_scan().scan_counter] = r.results.back().stamp_ns;
        }
        return false;
      },
      seconds);
  ClockErrors e;
  for (const auto& t : emu.emu().truth()) {
    const auto it = stamps.find(t.scan_counter);
    if (it != stamps.end())
      e.errors_s.push_back(1e-9 * static_cast<double>(it->second - t.first_beam_ns));
  }
  EXPECT_EQ(d.sick_counters().clock_resets, 0U);
  return e;
}

// Device clock -> host time against ground truth, with 3 ms of uniform network jitter and a
// device clock 80 ppm fast: after 1 s of warm-up the stamp error stays below 1 ms (the jitter's
// minimum is what the estimator tracks).
TEST(SickDriverEmulator, ClockEstimateAgainstTruth) {
  auto o = emulator_options();
  o.latency_jitter_s = 0.003;
  o.clock_drift_ppm = 80.0;
  const ClockErrors e = measure_clock(o, 4.0, 1.0);
  ASSERT_GT(e.errors_s.size(), 80U);
  std::printf(
      "clock error vs truth (3 ms jitter, 80 ppm): median %.1f us, |err| p95 %.1f us, "
      "max %.1f us over %zu scans\n",
      e.median() * 1e6, e.abs_quantile(0.95) * 1e6, e.abs_quantile(1.0) * 1e6, e.errors_s.size());
  EXPECT_LT(std::abs(e.median()), 0.001);
  EXPECT_LT(e.abs_quantile(0.95), 0.0015);
}

// The device's u32 microsecond counter wraps during the run: no warp is reported, stamps stay
// right.
TEST(SickDriverEmulator, ClockSurvivesCounterWrap) {
  auto o = emulator_options();
  o.clock_start_us = 0xFFFFFFFFU - 1'500'000U;  // wraps 1.5 s in
  const ClockErrors e = measure_clock(o, 3.0, 0.3);
  ASSERT_GT(e.errors_s.size(), 60U);
  EXPECT_LT(e.abs_quantile(1.0), 0.002);
}

// Streaming acquire() allocates nothing.
TEST(SickDriverEmulator, AcquireDoesNotAllocate) {
  EmulatorThread emu(emulator_options());
  SickDriver d(driver_params(emu.port()), SensorMount{});
  ASSERT_TRUE(run_driver(d, batches_at_least(3), 5.0).done);
  std::vector<ObstaclePoint> slot(4000);
  int batches = 0;
  std::size_t allocations = 0;
  const MonoTimeNs end = mono_now() + 500'000'000;
  while (mono_now() < end) {
    {
      test::AllocationCounter counter;
      if (d.acquire(mono_now(), slot).status == Status::kBatch) ++batches;
      allocations += counter.allocations();
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(3));
  }
  EXPECT_GT(batches, 10);
  EXPECT_EQ(allocations, 0U);
}

}  // namespace
}  // namespace safetrack::drivers::sick
