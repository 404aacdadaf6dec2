// Test publisher for the cross-process tests: publishes samples with content derived from the
// sample number k = 1, 2, ... so that a subscriber in another process can check every value.
//
//   dds_test_publisher --topic tracks|safety|health --robot-id ID --domain N
//                      [--count N (0 = until SIGTERM)] [--period-ms P] [--wait-match-s S]
//
// Tracks sample k: cycle k, stamp_ns 1000 + k, grid cell 0.1 m with origin (-5, -5), three tracks
// j = 0, 1, 2 with id 100 k + j + 1, x = k + 0.25 j, y = -0.5 j, vx = 0.1 j, vy = 0.2, footprint
// cells (j, -j) and (j + 1, -j). Safety command k: SLOW, speed_scale 0.5, reason TRACK,
// track_id k. Health k: DEGRADED, one sensor "front_lidar" with k batches, one assumption.
//
// Exit codes: 0 = published; 2 = usage or DDS error; 3 = no subscriber matched in time.
#include <CLI/CLI.hpp>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <string>
#include <thread>

#include "safetrack/ipc/dds/dds.hpp"

namespace {

namespace dds = safetrack::ipc::dds;

std::atomic<bool> g_stop{false};
extern "C" void on_signal(int /*signal*/) {
  g_stop.store(true);
}

/// Sleeps in short slices so that SIGTERM ends the program promptly.
void sleep_ms(int ms) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(ms);
  while (!g_stop.load() && std::chrono::steady_clock::now() < end) {
    std::this_thread::sleep_for(std::chrono::milliseconds(std::min(ms, 5)));
  }
}

template <typename Writer>
bool wait_for_reader(const Writer& writer, double timeout_s) {
  const auto end = std::chrono::steady_clock::now() +
                   std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                       std::chrono::duration<double>(timeout_s));
  while (!g_stop.load() && std::chrono::steady_clock::now() < end) {
    auto s = writer.status();
    if (s && s->matched_readers > 0) {
      return true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return false;
}

void fill_tracks(dds::TracksSample& s, std::uint64_t k) {
  s.clear();
  s.set_stamp(static_cast<safetrack::MonoTimeNs>(1000 + k), k);
  s.set_grid({0.1, -5.0, -5.0});
  for (std::uint64_t j = 0; j < 3; ++j) {
    dds::TrackData t;
    t.id = 100 * k + j + 1;
    t.x_m = static_cast<double>(k) + 0.25 * static_cast<double>(j);
    t.y_m = -0.5 * static_cast<double>(j);
    t.vx_mps = 0.1 * static_cast<double>(j);
    t.vy_mps = 0.2;
    t.covariance[0] = 0.01;
    t.covariance[5] = 0.01;
    t.is_moving = j != 0;
    t.dynamic_candidate = j == 1;
    t.static_background = j == 2;
    t.structure_id = j == 2 ? 7 : 0;
    t.height_max_m = 1.7;
    t.sensor_mask = 1;
    t.state = dds::TrackState::kConfirmed;
    const auto ij = static_cast<std::int16_t>(j);
    const std::array<dds::FootprintCell, 2> cells{
        {{ij, static_cast<std::int16_t>(-ij)},
         {static_cast<std::int16_t>(ij + 1), static_cast<std::int16_t>(-ij)}}};
    (void)s.add_track(t, cells);
  }
}

}  // namespace

int main(int argc, char** argv) {
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  CLI::App app{"safetrack DDS test publisher"};
  std::string topic = "tracks";
  std::string robot_id;
  std::uint32_t domain = 0;
  std::uint64_t count = 10;
  int period_ms = 20;
  double wait_match_s = 10.0;
  app.add_option("--topic", topic)->check(CLI::IsMember({"tracks", "safety", "health"}));
  app.add_option("--robot-id", robot_id)->required();
  app.add_option("--domain", domain)->check(CLI::Range(0, 232));
  app.add_option("--count", count);
  app.add_option("--period-ms", period_ms)->check(CLI::Range(1, 10000));
  app.add_option("--wait-match-s", wait_match_s)->check(CLI::NonNegativeNumber);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }

  auto context = dds::DdsContext::create(dds::DdsContextOptions::for_domain(domain));
  if (!context) {
    std::fprintf(stderr, "publisher: %s\n", context.error().message.c_str());
    return 2;
  }
  const dds::WriterOptions options = dds::WriterOptions::for_robot(robot_id);
  auto run = [&](auto writer_result, auto& sample, auto fill) -> int {
    if (!writer_result) {
      std::fprintf(stderr, "publisher: %s\n", writer_result.error().message.c_str());
      return 2;
    }
    auto& writer = *writer_result;
    if (wait_match_s > 0.0 && !wait_for_reader(writer, wait_match_s)) {
      std::fprintf(stderr, "publisher: no subscriber matched within %.1f s\n", wait_match_s);
      return 3;
    }
    for (std::uint64_t k = 1; !g_stop.load() && (count == 0 || k <= count); ++k) {
      fill(sample, k);
      if (auto ok = writer.write(sample); !ok) {
        std::fprintf(stderr, "publisher: %s\n", ok.error().message.c_str());
        return 2;
      }
      sleep_ms(period_ms);
    }
    return 0;
  };

  if (topic == "tracks") {
    dds::TracksSample sample(8, 32);
    return run(dds::TrackWriter::create(*context, options), sample, fill_tracks);
  }
  if (topic == "safety") {
    dds::SafetyCommandData sample;
    return run(dds::SafetyCommandWriter::create(*context, options), sample,
               [](dds::SafetyCommandData& c, std::uint64_t k) {
                 c.stamp_ns = static_cast<safetrack::MonoTimeNs>(1000 + k);
                 c.command = dds::SafetyCommandKind::kSlow;
                 c.speed_scale = 0.5;
                 c.reason = dds::SafetyReason::kTrack;
                 c.track_id = k;
                 c.min_distance_m = 1.5;
                 c.fault_bits = dds::fault_bit(dds::SafetyReason::kTrack);
               });
  }
  dds::HealthSample sample;
  return run(dds::HealthWriter::create(*context, options), sample,
             [](dds::HealthSample& h, std::uint64_t k) {
               h.clear();
               h.set_stamp(static_cast<safetrack::MonoTimeNs>(1000 + k));
               h.set_state(dds::HealthState::kDegraded);
               (void)h.add_sensor({"front_lidar", dds::SensorState::kOk, 5.0, k, 0, 0, 0});
               (void)h.add_assumption("odometry disabled: robot assumed stationary");
             });
}
