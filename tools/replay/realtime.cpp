#include "realtime.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <csignal>
#include <fstream>
#include <limits>
#include <numbers>
#include <thread>
#include <vector>

#include "safetrack/daemon/realtime.hpp"
#include "safetrack/ipc/dds/dds.hpp"
#include "sick_emulator.hpp"

namespace safetrack::replay {
namespace {

std::atomic<bool> g_stop{false};
extern "C" void on_signal(int /*unused*/) {
  g_stop.store(true);
}

// The daemon's clock and sleep (an interrupting signal does not cut a sleep short: every wait
// here is at most one odometry interval or 10 ms, so a stop request is seen soon).
using daemon::mono_now_ns;
using daemon::sleep_until_ns;

}  // namespace

Expected<RealtimeStats, std::string> replay_realtime(const BagContents& bag,
                                                     const RealtimeOptions& options) {
  if (bag.scans.size() < 2) return Unexpected{std::string("the bag holds fewer than 2 scans")};
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  const LaserScanMsg& first = bag.scans.front().msg;
  const std::int64_t bag_t0 = first.header.stamp_ns;
  const double period_s = 1e-9 *
                          static_cast<double>(bag.scans.back().msg.header.stamp_ns - bag_t0) /
                          static_cast<double>(bag.scans.size() - 1);
  tools::SickEmulatorOptions eo;
  eo.port = options.port;
  eo.model = tools::EmulatedModel::kTim;
  eo.beams = static_cast<int>(first.ranges.size());
  eo.fov_deg =
      static_cast<double>(first.angle_increment) * (eo.beams - 1) * 180.0 / std::numbers::pi;
  eo.rate_hz = 1.0 / period_s;
  eo.max_range_m = first.range_max > 0.0F ? first.range_max : 20.0;
  eo.range_noise_m = 0.0;

  // Served scans in order: the k-th scan the emulator encodes is the bag's k-th.
  std::atomic<std::size_t> next{0};
  std::atomic<std::int64_t> first_host_ns{0};
  eo.range_source = [&](double /*t_s*/, std::span<float> out) -> std::size_t {
    const std::size_t k = next.fetch_add(1);
    if (k == 0) first_host_ns.store(mono_now_ns());
    if (k >= bag.scans.size()) {
      std::fill(out.begin(), out.end(), std::numeric_limits<float>::quiet_NaN());
      return out.size();
    }
    const LaserScanMsg& s = bag.scans[k].msg;
    const std::size_t n = std::min(out.size(), s.ranges.size());
    for (std::size_t i = 0; i < n; ++i) {
      const float r = s.ranges[i];
      out[i] = r >= s.range_min && r <= s.range_max ? r : std::numeric_limits<float>::quiet_NaN();
    }
    return n;
  };
  auto emulator = tools::SickEmulator::create(eo);
  if (!emulator) return Unexpected{"SICK emulator: " + emulator.error()};
  std::atomic<bool> stop_emulator{false};
  std::thread serve([&] { (*emulator)->run(stop_emulator); });
  const auto finish = [&] {
    stop_emulator.store(true);
    serve.join();
  };

  auto context = ipc::dds::DdsContext::create(ipc::dds::DdsContextOptions::for_domain(0));
  if (!context) {
    finish();
    return Unexpected{"DDS: " + context.error().message};
  }
  auto writer = ipc::dds::OdometryWriter::create(
      *context, ipc::dds::WriterOptions::for_robot(options.robot_id));
  if (!writer) {
    finish();
    return Unexpected{"DDS odometry writer: " + writer.error().message};
  }

  // Wait for the daemon to subscribe (the first scan served).
  const std::int64_t give_up =
      mono_now_ns() + static_cast<std::int64_t>(options.wait_for_client_s * 1e9);
  while (first_host_ns.load() == 0 && !g_stop && mono_now_ns() < give_up)
    sleep_until_ns(mono_now_ns() + 5'000'000);
  if (first_host_ns.load() == 0) {
    finish();
    return Unexpected{std::string("no client subscribed to the emulated SICK on 127.0.0.1:") +
                      std::to_string((*emulator)->port())};
  }
  // Bag time b plays at host time b - bag_t0 + host_t0.
  const std::int64_t offset = first_host_ns.load() - bag_t0;
  RealtimeStats stats;
  std::vector<const BagOdometry*> odometry;
  for (const BagOdometry& o : bag.odometry) odometry.push_back(&o);
  std::stable_sort(odometry.begin(), odometry.end(),
                   [](const BagOdometry* a, const BagOdometry* b) {
                     return a->msg.header.stamp_ns < b->msg.header.stamp_ns;
                   });
  for (const BagOdometry* o : odometry) {
    if (g_stop) break;
    const std::int64_t host = o->msg.header.stamp_ns + offset;
    if (host < first_host_ns.load() - 200'000'000) continue;  // long before the first scan
    sleep_until_ns(host);
    ipc::dds::OdometryData d;
    d.stamp_ns = host;
    d.pose_odom = {o->msg.x_m, o->msg.y_m, o->msg.yaw_rad};
    d.twist_base = {o->msg.vx_mps, o->msg.vy_mps, o->msg.wz_radps};
    if (writer->write(d)) ++stats.odometry_published;
  }
  // The scans after the last odometry message, then one more period.
  const std::int64_t end =
      bag.scans.back().msg.header.stamp_ns + offset + static_cast<std::int64_t>(2 * period_s * 1e9);
  while (!g_stop && mono_now_ns() < end) sleep_until_ns(std::min(end, mono_now_ns() + 10'000'000));
  const std::vector<tools::SickTruth> truth = (*emulator)->truth();
  finish();
  stats.scans_served = std::min(truth.size(), bag.scans.size());
  if (!options.time_map_file.empty()) {
    std::ofstream map(options.time_map_file);
    for (std::size_t k = 0; k < stats.scans_served; ++k) {
      map << "{\"scan\":" << k << ",\"host_ns\":" << truth[k].first_beam_ns
          << ",\"bag_stamp_ns\":" << bag.scans[k].msg.header.stamp_ns << "}\n";
    }
    if (!map) return Unexpected{"cannot write " + options.time_map_file};
  }
  return stats;
}

}  // namespace safetrack::replay
