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

// Telegrams that arrive in one socket read are delivered one per acquire(), oldest first, each
// with its own stamp and the receive stamp of that read; has_buffered_scan() says another is
// waiting. (Until issue 12 a call kept only the newest scan of its read and dropped the rest.)
TEST(SickDriverEmulator, TelegramsOfOneReadDeliveredOnePerCallInOrder) {
  EmulatorThread emu(emulator_options());  // 50 Hz
  SickDriver d(driver_params(emu.port()), SensorMount{});
  ASSERT_TRUE(run_driver(d, batches_at_least(3), 5.0).done) << to_string(d.last_fault().fault);
  std::vector<ObstaclePoint> slot(4000);
  struct Delivered {
    std::uint16_t scan_counter;
    MonoTimeNs stamp_ns;
    MonoTimeNs received_ns;
  };
  std::vector<Delivered> delivered;
  int reads_with_several = 0;
  for (int attempt = 0; attempt < 20 && reads_with_several < 3; ++attempt) {
    // Not reading for a while lets several scans queue in the socket: the next call reads
    // them in one go.
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    std::size_t first = delivered.size();
    bool more = true;
    while (more) {
      const AcquireResult r = d.acquire(mono_now(), slot);
      more = d.has_buffered_scan();
      if (r.status != Status::kBatch) continue;
      EXPECT_EQ(r.received_ns, d.last_scan().host_receive_ns);
      delivered.push_back({d.last_scan().scan_counter, r.stamp_ns, r.received_ns});
    }
    // Two scans with one receive stamp came from one read and took two calls.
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
    // In order, none skipped (the counter of the scan before the sleep and after it too).
    EXPECT_EQ(delivered[k].scan_counter,
              static_cast<std::uint16_t>(delivered[k - 1].scan_counter + 1))
        << k;
    EXPECT_GT(delivered[k].stamp_ns, delivered[k - 1].stamp_ns) << k;
    EXPECT_GE(delivered[k].received_ns, delivered[k - 1].received_ns) << k;
    EXPECT_GT(delivered[k].received_ns, 0);
  }
  const SickCounters c = d.sick_counters();
  EXPECT_EQ(c.dropped_scans, 0U);
  EXPECT_EQ(c.scan_counter_gaps, 0U);
  EXPECT_EQ(c.faults, 0U);
  const DriverCounters dc = d.counters();
  EXPECT_EQ(dc.telegrams, dc.batches);  // every scan telegram received was delivered
  EXPECT_EQ(dc.dropped_superseded, 0U);
  EXPECT_GE(d.wait_fd(), 0);
}

// The same in CoLa-A, with a device name containing spaces in every scan.
TEST(SickDriverEmulator, HandshakeAndStreamingColaA) {
  auto o = emulator_options(Encoding::kColaA);
  o.device_name = "front left TiM";
  o.model = tools::EmulatedModel::kLms1xx;  // 8-bit RSSI channel
  EmulatorThread emu(o);
  auto p = driver_params(emu.port(), Encoding::kColaA);
  p.family = SickFamily::kLms1xx;  // the identity the emulated LMS1xx answers DeviceIdent with
  SickDriver d(p, SensorMount{});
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
  EXPECT_EQ(d.sensor_fault(), SensorFault::kProtocolError);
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

// ------------------------------------------------------------------------------------------
// The condition every result reports (issue 11, items 5 and 12): each way down has its name.

auto reports(SensorFault f) {
  return [f](const SickDriver&, const DriverRun& r) { return r.results.back().fault == f; };
}

/// An emulator with `o` and a driver on it (params tuned by `tune`).
struct Device {
  explicit Device(const SickEmulatorOptions& o,
                  const std::function<void(SickParams&)>& tune = nullptr)
      : emu(o), driver(tuned(emu.port(), tune), SensorMount{}) {}
  static SickParams tuned(std::uint16_t port, const std::function<void(SickParams&)>& tune) {
    SickParams p = driver_params(port);
    if (tune) tune(p);
    return p;
  }
  /// Runs the driver until a result reports `f` (5 s at most).
  DriverRun until(SensorFault f) { return run_driver(driver, reports(f), 5.0); }

  EmulatorThread emu;
  SickDriver driver;
};

SickEmulatorOptions with(const std::function<void(SickEmulatorOptions&)>& set) {
  SickEmulatorOptions o = emulator_options();
  set(o);
  return o;
}

// A covered or dazzled lidar: fresh scans without a single echo. The batches still come (the
// sensor is not stale), so only the condition can say that its sector is unseen, not empty.
TEST(SickDriverCondition, BlindedLidarIsBlind) {
  Device dev(with([](auto& o) { o.blinded = true; }));
  const DriverRun run = dev.until(SensorFault::kTooFewReturns);
  ASSERT_TRUE(run.done) << to_string(dev.driver.last_fault().fault);
  EXPECT_EQ(run.results.back().condition, SensorCondition::kBlind);
  EXPECT_EQ(run.results.back().status, Status::kBatch);
  EXPECT_EQ(run.results.back().point_count, 0U);
  // Blinded from power-on, never trusted: blind at its first scan (not after blind_after_scans,
  // which only applies to a sensor that has delivered a plausible scan).
  EXPECT_GE(dev.driver.sick_counters().scans, 1U);
}

TEST(SickDriverCondition, BlockedNearFieldIsBlind) {
  Device dev(with([](auto& o) { o.near_field_blocked = true; }));
  const DriverRun run = dev.until(SensorFault::kNearFieldBlocked);
  ASSERT_TRUE(run.done) << to_string(dev.driver.sensor_fault());
  EXPECT_EQ(run.results.back().condition, SensorCondition::kBlind);
}

// Device status "0 1" (device error): the scans are dropped and the sensor is faulted, with the
// status bytes as detail; the connection stays up.
TEST(SickDriverCondition, DeviceErrorStatusIsFaulted) {
  Device dev(with([](auto& o) { o.device_status = {0, 1}; }));
  const DriverRun run = run_driver(
      dev.driver,
      [](const SickDriver& d, const DriverRun&) {
        return d.sick_counters().device_status_errors >= 5;
      },
      5.0);
  ASSERT_TRUE(run.done);
  EXPECT_EQ(run.results.back().condition, SensorCondition::kFaulted);
  EXPECT_EQ(run.results.back().fault, SensorFault::kDeviceStatus);
  EXPECT_EQ(run.results.back().fault_detail, 0x0001U);
  EXPECT_EQ(run.by_status.count(Status::kBatch), 0U);
  EXPECT_EQ(dev.driver.sick_counters().connects, 1U);
}

// Device status "0 4" (contamination error): the scans still carry real obstacles and are
// delivered, but the sensor is blind: a dirty window hides what is behind it.
TEST(SickDriverCondition, ContaminationErrorIsBlind) {
  Device dev(with([](auto& o) { o.device_status = {0, 4}; }));
  const DriverRun run = dev.until(SensorFault::kContaminated);
  ASSERT_TRUE(run.done) << to_string(dev.driver.sensor_fault());
  EXPECT_EQ(run.results.back().condition, SensorCondition::kBlind);
  EXPECT_EQ(run.results.back().status, Status::kBatch);
  EXPECT_GT(run.results.back().point_count, 0U);
  EXPECT_EQ(run.results.back().fault_detail, 0x0004U);
}

// Device status "1 0" is what a real LMS111 sends in its first frames after the start of
// measurement (and the LMS4000 while its laser is off): not a device error in SICK's listing.
// The scans are delivered and judged by their returns like any other.
TEST(SickDriverCondition, FirstStatusByteIsNoDeviceError) {
  Device dev(with([](auto& o) { o.device_status = {1, 0}; }));
  const DriverRun run = run_driver(dev.driver, batches_at_least(10), 5.0);
  ASSERT_TRUE(run.done) << to_string(dev.driver.last_fault().fault);
  EXPECT_EQ(dev.driver.sick_counters().device_status_errors, 0U);
  EXPECT_GE(dev.driver.sick_counters().laser_off_scans, 10U);
  EXPECT_EQ(run.results.back().condition, SensorCondition::kOk);
}

// A device calling itself something else (here a Hokuyo) is refused at connect, before a single
// scan of it is read as SICK data.
TEST(SickDriverCondition, WrongIdentityRefused) {
  Device dev(with([](auto& o) { o.ident = "UTM-30LX"; }));
  const DriverRun run = run_driver(
      dev.driver,
      [](const SickDriver& d, const DriverRun&) { return d.sick_counters().faults >= 2; }, 5.0);
  ASSERT_TRUE(run.done);
  const SickDriver& d = dev.driver;
  EXPECT_EQ(d.last_fault().fault, SickFault::kWrongIdentity);
  EXPECT_EQ(d.last_fault().state, SickState::kIdentify);
  EXPECT_EQ(d.device_name(), "UTM-30LX");
  EXPECT_EQ(run.results.back().fault, SensorFault::kWrongIdentity);
  EXPECT_EQ(run.results.back().condition, SensorCondition::kFaulted);
  EXPECT_EQ(d.sick_counters().sessions, 0U);
  EXPECT_EQ(run.by_status.count(Status::kBatch), 0U);
}

// The family decides the expected name; identity_prefix overrides it.
TEST(SickDriverCondition, IdentityFollowsFamilyAndPrefix) {
  const auto lms5xx = with([](auto& o) { o.model = tools::EmulatedModel::kLms5xx; });
  {
    Device dev(lms5xx);
    EXPECT_EQ(dev.driver.expected_identity(), "TiM");
    EXPECT_TRUE(dev.until(SensorFault::kWrongIdentity).done);
  }
  {
    Device dev(lms5xx, [](SickParams& p) { p.family = SickFamily::kLms5xx; });
    EXPECT_EQ(dev.driver.expected_identity(), "LMS5");
    ASSERT_TRUE(run_driver(dev.driver, batches_at_least(3), 5.0).done)
        << to_string(dev.driver.last_fault().fault);
    EXPECT_EQ(dev.driver.device_name(), "LMS5xx");
  }
  Device dev(lms5xx, [](SickParams& p) {
    p.family = SickFamily::kLms5xx;
    p.identity_prefix = "LMS1";
  });
  EXPECT_TRUE(dev.until(SensorFault::kWrongIdentity).done);
}

TEST(SickDriverCondition, LoginRejectedNamed) {
  Device dev(with([](auto& o) { o.reject_login = true; }));
  const DriverRun run = dev.until(SensorFault::kLoginRejected);
  ASSERT_TRUE(run.done) << to_string(dev.driver.last_fault().fault);
  EXPECT_EQ(dev.driver.last_fault().fault, SickFault::kLoginRejected);
  EXPECT_EQ(run.results.back().condition, SensorCondition::kFaulted);
}

// sFA: the cause and the device's error code travel with the result.
TEST(SickDriverCondition, SfaCodeReported) {
  Device dev(with([](auto& o) { o.wrong_answers = true; }));
  const DriverRun run = dev.until(SensorFault::kDeviceError);
  ASSERT_TRUE(run.done);
  EXPECT_EQ(run.results.back().fault_detail,
            static_cast<std::uint32_t>(SopasError::kMethodAccessDenied));
}

// Connection refused is named in every result while the driver backs off, not only in the call
// that saw it: the sensor stays "faulted: connection refused" until data comes.
TEST(SickDriverCondition, RefusedStaysNamedThroughTheBackoff) {
  SickDriver d(driver_params(closed_port()), SensorMount{});
  const DriverRun run = run_driver(
      d, [](const SickDriver&, const DriverRun&) { return false; }, 0.3);
  ASSERT_FALSE(run.results.empty());
  for (const AcquireResult& r : run.results) {
    EXPECT_EQ(r.fault, SensorFault::kConnectionRefused);
    EXPECT_EQ(r.condition, SensorCondition::kFaulted);
  }
  EXPECT_GT(run.by_status.at(Status::kNoData), 0);
}

// A device with more beams than max_beams: named as such, not counted as malformed telegrams.
TEST(SickDriverCondition, TooManyBeamsNamed) {
  Device dev(emulator_options(), [](SickParams& p) { p.max_beams = 500; });  // 811 beams
  const DriverRun run = dev.until(SensorFault::kTooManyBeams);
  ASSERT_TRUE(run.done) << to_string(dev.driver.last_fault().fault);
  EXPECT_EQ(dev.driver.last_fault().fault, SickFault::kTooManyBeams);
  EXPECT_GE(dev.driver.sick_counters().too_many_beams, 1U);
  EXPECT_EQ(dev.driver.sick_counters().malformed, 0U);
  EXPECT_EQ(dev.driver.counters().malformed, 0U);
}

// Three drops, three faults: each is counted by the driver (the daemon stores this count, not
// the number of kFault results: a drop right after a scan returns kBatch) and named
// "connection lost" until the next session streams, which clears it.
TEST(SickDriverCondition, EveryConnectionDropCountedAndNamed) {
  Device dev(with([](auto& o) {
    o.disconnect_after_s = 0.3;
    o.disconnect_count = 3;
  }));
  int named = 0;
  SensorFault previous = SensorFault::kNone;
  const DriverRun run = run_driver(
      dev.driver,
      [&](const SickDriver& d, const DriverRun& r) {
        const SensorFault f = r.results.back().fault;
        if (f == SensorFault::kConnectionLost && previous != f) ++named;
        previous = f;
        return d.sick_counters().sessions >= 4 && f == SensorFault::kNone &&
               r.results.back().status == Status::kBatch;
      },
      10.0);
  ASSERT_TRUE(run.done) << to_string(dev.driver.last_fault().fault);
  EXPECT_EQ(dev.emu.emu().stats().disconnects_injected, 3U);
  EXPECT_EQ(dev.driver.counters().faults, 3U);
  EXPECT_EQ(named, 3);
  EXPECT_EQ(run.results.back().condition, SensorCondition::kOk);
}

}  // namespace
}  // namespace safetrack::drivers::sick
