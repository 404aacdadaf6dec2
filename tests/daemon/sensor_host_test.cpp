// SensorHost (daemon/safetrackd/sensor_host.hpp): one sensor's loop writing its ring, the same
// in safetrackd's sensor threads and in a safetrack-driver process. A scripted driver stands in
// for the device; the ring is read back as the fusion thread reads it.
#include "sensor_host.hpp"

#include <gtest/gtest.h>
#include <spdlog/sinks/null_sink.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstring>
#include <random>
#include <thread>
#include <vector>

namespace safetrack::daemon {
namespace {

using namespace std::chrono_literals;

/// Delivers a batch of `points` points on every call (stamped with the call's time), with the
/// condition and fault the test sets.
class ScriptedDriver : public drivers::SensorDriver {
 public:
  explicit ScriptedDriver(std::uint32_t points) : points_(points) {}
  SensorKind kind() const override { return SensorKind::kLidar2D; }
  drivers::AcquireResult acquire(MonoTimeNs now_ns, std::span<ObstaclePoint> out) override {
    calls.fetch_add(1);
    drivers::AcquireResult r;
    r.condition = condition.load();
    r.fault = fault.load();
    const std::uint32_t n =
        std::min<std::uint32_t>(points_, static_cast<std::uint32_t>(out.size()));
    for (std::uint32_t i = 0; i < n; ++i)
      out[i] = ObstaclePoint{1.0F + static_cast<float>(i), 2.0F, 0.2F};
    r.status = drivers::AcquireResult::Status::kBatch;
    r.point_count = n;
    r.stamp_ns = now_ns;
    ++counters_.batches;
    ++counters_.telegrams;
    return r;
  }
  drivers::DriverCounters counters() const override { return counters_; }

  std::atomic<std::uint64_t> calls{0};
  std::atomic<drivers::SensorCondition> condition{drivers::SensorCondition::kOk};
  std::atomic<drivers::SensorFault> fault{drivers::SensorFault::kNone};

 private:
  std::uint32_t points_;
  drivers::DriverCounters counters_;
};

SensorHost::Options options_at(std::uint16_t index) {
  SensorHost::Options options;
  options.index = index;
  return options;
}

MonoTimeNs now_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return ts.tv_sec * 1'000'000'000LL + ts.tv_nsec;
}

std::string unique_ring(const char* what) {
  static int n = 0;
  return "/st_host_test_" + std::to_string(getpid()) + "_" + what + "_" + std::to_string(++n);
}

struct HostFixture : ::testing::Test {
  HostFixture() {
    config.name = "front";
    config.rate_hz = 100.0;  // a call every 10 ms
    config.ring.capacity = 8;
    config.ring.slot_bytes = static_cast<std::uint32_t>(batch_bytes(16));
  }
  ipc::ShmRing make_ring(std::size_t slot_bytes, std::size_t capacity, const char* what) {
    auto ring = ipc::ShmRing::create(unique_ring(what), slot_bytes, capacity,
                                     ipc::CreateOptions{.role = ipc::Role::kProducerConsumer});
    EXPECT_TRUE(ring.has_value()) << ring.error().message;
    return std::move(*ring);
  }
  /// Runs `host` on a thread until `until` holds (or 10 s), then stops it.
  template <class Until>
  void run_until(SensorHost& host, Until until) {
    std::atomic<bool> stop{false};
    std::thread t([&] { host.run(stop); });
    const auto deadline = std::chrono::steady_clock::now() + 10s;
    while (!until() && std::chrono::steady_clock::now() < deadline)
      std::this_thread::sleep_for(5ms);
    stop.store(true);
    t.join();
  }

  SensorConfig config;
  std::shared_ptr<spdlog::logger> log =
      std::make_shared<spdlog::logger>("test", std::make_shared<spdlog::sinks::null_sink_mt>());
  SensorThreadCounters counters;
};

TEST_F(HostFixture, CommitsEveryBatchWithItsHeaderIntoTheRing) {
  ScriptedDriver driver(5);
  ipc::ShmRing ring = make_ring(config.ring.slot_bytes, config.ring.capacity, "batches");
  SensorHost host(config, options_at(3), driver, nullptr, ring, counters, log);
  run_until(host, [&] { return ring.size_approx() >= 4; });
  std::vector<BatchHeader> headers;
  const std::size_t n = ring.consume_all([&](std::span<const std::byte> bytes) {
    BatchHeader h;
    ASSERT_GE(bytes.size(), sizeof h);
    std::memcpy(&h, bytes.data(), sizeof h);
    EXPECT_EQ(bytes.size(), batch_bytes(h.point_count));
    ObstaclePoint p;
    std::memcpy(&p, bytes.data() + sizeof h + sizeof p, sizeof p);  // the second point
    EXPECT_FLOAT_EQ(p.x_m, 2.0F);
    headers.push_back(h);
  });
  ASSERT_GE(n, 4U);
  for (std::size_t i = 0; i < headers.size(); ++i) {
    EXPECT_EQ(headers[i].sequence, i + 1);
    EXPECT_EQ(headers[i].sensor_index, 3);
    EXPECT_EQ(headers[i].point_count, 5U);
    EXPECT_EQ(headers[i].kind, SensorKind::kLidar2D);
    EXPECT_GE(headers[i].committed_ns, headers[i].stamp_ns);
    if (i > 0) {
      EXPECT_GT(headers[i].stamp_ns, headers[i - 1].stamp_ns);
    }
  }
  EXPECT_GE(counters.telegrams.load(), headers.size());
  // The producer's heartbeat is what a consumer in another process judges it alive by.
  EXPECT_GT(ring.status().producer_heartbeat_ns, 0);
}

TEST_F(HostFixture, AFullRingCountsTheLostBatchAndKeepsCallingTheDriver) {
  ScriptedDriver driver(5);
  ipc::ShmRing ring = make_ring(config.ring.slot_bytes, 2, "full");  // nobody consumes
  SensorHost host(config, SensorHost::Options{}, driver, nullptr, ring, counters, log);
  run_until(host, [&] { return counters.dropped_ring_full.load() >= 3; });
  EXPECT_GE(counters.dropped_ring_full.load(), 3U);
  EXPECT_EQ(ring.size_approx(), 2U);
  EXPECT_GE(driver.calls.load(), 5U);
}

TEST_F(HostFixture, SilencedSensorStopsDeliveringAndBeating) {
  ScriptedDriver driver(5);
  ipc::ShmRing ring = make_ring(config.ring.slot_bytes, config.ring.capacity, "silent");
  SensorHost::Options options;
  options.epoch_ns = now_ns();
  options.fault_injection.silence_sensor = "front";
  options.fault_injection.silence_sensor_after_s = 0.0;
  SensorHost host(config, options, driver, nullptr, ring, counters, log);
  std::atomic<bool> stop{false};
  std::thread t([&] { host.run(stop); });
  std::this_thread::sleep_for(100ms);
  stop.store(true);
  t.join();
  EXPECT_EQ(driver.calls.load(), 0U);
  EXPECT_EQ(ring.status().producer_heartbeat_ns, 0);
}

TEST_F(HostFixture, StatusRingCarriesTheConditionAtOnceAndTheCounters) {
  ScriptedDriver driver(5);
  ipc::ShmRing ring = make_ring(config.ring.slot_bytes, config.ring.capacity, "data");
  ipc::ShmRing status = make_ring(kStatusRingSlotBytes, kStatusRingCapacity, "status");
  SensorHost host(config, options_at(1), driver, nullptr, ring, counters, log);
  host.set_status_ring(&status);
  driver.condition.store(drivers::SensorCondition::kBlind);
  driver.fault.store(drivers::SensorFault::kTooFewReturns);
  SensorThreadCounters seen;  // what the consumer process rebuilds
  std::uint64_t records = 0;
  run_until(host, [&] {
    status.consume_all([&](std::span<const std::byte> bytes) {
      EXPECT_TRUE(apply_status_record(bytes, 1, seen));
      ++records;
    });
    return records >= 2;
  });
  status.consume_all(
      [&](std::span<const std::byte> bytes) { EXPECT_TRUE(apply_status_record(bytes, 1, seen)); });
  EXPECT_EQ(seen.condition.load(), static_cast<std::uint8_t>(drivers::SensorCondition::kBlind));
  EXPECT_EQ(seen.fault.load(), static_cast<std::uint8_t>(drivers::SensorFault::kTooFewReturns));
  EXPECT_GE(seen.telegrams.load(), 1U);
  EXPECT_LE(seen.telegrams.load(), counters.telegrams.load());
}

TEST(StatusRecord, RoundTripsAndRefusesWhatIsNotOne) {
  SensorThreadCounters c;
  c.condition.store(2);
  c.fault.store(7);
  c.fault_detail.store(0x0102);
  c.telegrams.store(41);
  c.depth_lost.store(3);
  DriverStatusRecord r = status_record_of(c, 4);
  SensorThreadCounters out;
  const auto bytes = std::as_bytes(std::span{&r, 1});
  ASSERT_TRUE(apply_status_record(bytes, 4, out));
  EXPECT_EQ(out.condition.load(), 2);
  EXPECT_EQ(out.fault.load(), 7);
  EXPECT_EQ(out.fault_detail.load(), 0x0102U);
  EXPECT_EQ(out.telegrams.load(), 41U);
  EXPECT_EQ(out.depth_lost.load(), 3U);

  SensorThreadCounters untouched;
  EXPECT_FALSE(apply_status_record(bytes, 5, untouched)) << "another sensor's record";
  EXPECT_FALSE(apply_status_record(bytes.first(bytes.size() - 1), 4, untouched)) << "short";
  DriverStatusRecord wrong = r;
  wrong.magic ^= 1U;
  EXPECT_FALSE(apply_status_record(std::as_bytes(std::span{&wrong, 1}), 4, untouched));
  wrong = r;
  wrong.version = 99;
  EXPECT_FALSE(apply_status_record(std::as_bytes(std::span{&wrong, 1}), 4, untouched));
  EXPECT_EQ(untouched.telegrams.load(), 0U);

  // Random bytes of every size are refused (passing magic, version and index by chance is
  // a 2^-80 event), never a crash.
  std::mt19937 rng(7);
  std::vector<std::byte> noise(sizeof(DriverStatusRecord) + 8);
  for (int i = 0; i < 2000; ++i) {
    for (auto& b : noise) b = static_cast<std::byte>(rng());
    const std::size_t size = rng() % noise.size();
    EXPECT_FALSE(apply_status_record(std::span{noise}.first(size), 4, untouched));
  }
}

TEST(ScenarioEpoch, SharedOnlyWhenASimulatedSensorRunsInItsOwnProcess) {
  Config config;
  config.sensors.resize(2);
  config.sensors[0].driver = SimLidarConfig{};
  config.sensors[1].driver = SickConfig{};
  EXPECT_FALSE(shares_scenario_epoch(config));
  EXPECT_EQ(scenario_epoch_ns(config, 1234), 1234);
  config.sensors[1].process = SensorProcess::kSeparate;  // a real lidar: no simulated world
  EXPECT_FALSE(shares_scenario_epoch(config));
  config.sensors[0].process = SensorProcess::kSeparate;
  EXPECT_TRUE(shares_scenario_epoch(config));
  EXPECT_EQ(scenario_epoch_ns(config, 1234), 0);
  config.simulation.emplace();
  config.simulation->epoch_ns = 777;  // set: the same in every process, whatever the sensors
  EXPECT_EQ(scenario_epoch_ns(config, 1234), 777);
  config.sensors[0].process = SensorProcess::kInDaemon;
  EXPECT_EQ(scenario_epoch_ns(config, 1234), 777);
}

TEST(SensorRings, NamesAndSlotCheck) {
  EXPECT_EQ(ring_name("robo", "front"), "/safetrack.robo.front");
  EXPECT_EQ(ring_name("robo", status_channel("front")), "/safetrack.robo.front.status");
  Config config;
  config.sensors.resize(1);
  config.sensors[0].name = "front";
  config.sensors[0].driver = SimLidarConfig{};  // 541 beams
  config.sensors[0].ring.slot_bytes = 1024;
  const auto small = check_slot_size(config, 0);
  ASSERT_FALSE(small.has_value());
  EXPECT_NE(small.error().find("sensors[0].ring.slot_bytes"), std::string::npos) << small.error();
  config.sensors[0].ring.slot_bytes = static_cast<std::uint32_t>(batch_bytes(541));
  EXPECT_TRUE(check_slot_size(config, 0).has_value());
}

}  // namespace
}  // namespace safetrack::daemon
