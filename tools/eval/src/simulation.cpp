#include "safetrack/eval/simulation.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <numbers>

#include "safetrack/drivers/sim/sim_lidar.hpp"

namespace safetrack::eval {

SimRig SimRig::demo_robot() {
  constexpr double kPi = std::numbers::pi;
  SimRig rig;
  sim::SimLidarParams p;  // 270 deg, 541 beams, 20 m, 1 cm noise
  p.beam_divergence_rad = 0.01;
  rig.lidars.push_back(Lidar{LidarSpec{{0.4, 0.3, 0.2, kPi / 4}, p}, 15.0, 0.0});
  rig.lidars.push_back(Lidar{LidarSpec{{-0.4, -0.3, 0.2, -3 * kPi / 4}, p}, 15.0, 0.031});
  return rig;
}

MonoTimeNs sim_stamp(double t_s) {
  return kSimEpochNs + static_cast<MonoTimeNs>(std::llround(t_s * 1e9));
}

std::vector<std::size_t> max_points_per_sensor(const SimRig& rig) {
  std::vector<std::size_t> max_points;
  max_points.reserve(rig.lidars.size());
  for (const SimRig::Lidar& l : rig.lidars) {
    max_points.push_back(static_cast<std::size_t>(std::max(1, l.spec.params.beams)));
  }
  return max_points;
}

Expected<std::uint64_t, std::string> run_simulation(const sim::SimWorld& world,
                                                    const SimulationParams& params,
                                                    TrackingPipeline& pipeline,
                                                    const CycleCallback& on_cycle) {
  const SimRig& rig = params.rig;
  if (!(rig.fusion_rate_hz > 0.0)) return Unexpected{std::string("fusion rate must be > 0")};
  std::vector<std::unique_ptr<sim::SimLidar>> lidars;
  std::vector<double> next_scan_s;
  std::vector<std::uint64_t> sequence;
  for (std::size_t i = 0; i < rig.lidars.size(); ++i) {
    const SimRig::Lidar& l = rig.lidars[i];
    if (!(l.rate_hz > 0.0)) return Unexpected{std::string("lidar rate must be > 0")};
    lidars.push_back(std::make_unique<sim::SimLidar>(world, l.spec.mount, l.spec.params,
                                                     kSimEpochNs, params.seed + i));
    next_scan_s.push_back(l.phase_s);
    sequence.push_back(0);
  }
  const std::vector<std::size_t> max_points = max_points_per_sensor(rig);
  const std::size_t largest =
      max_points.empty() ? 0 : *std::max_element(max_points.begin(), max_points.end());
  std::vector<ObstaclePoint> buffer(largest);
  sim::SimOdometry odometry(world, rig.odometry, params.seed * 7919 + 17);

  const double dt = 1.0 / rig.fusion_rate_hz;
  Pose2D last_odometry;
  bool have_odometry = false;
  std::uint64_t cycles = 0;
  for (std::int64_t k = 1;; ++k) {
    const double t = static_cast<double>(k) * dt;
    if (t > params.duration_s + 1e-9) break;
    // Sensor threads: every scan due by now, in order; the pipeline keeps each sensor's latest.
    const auto start = std::chrono::steady_clock::now();
    double scans_s = 0.0;
    pipeline.begin();
    for (std::size_t i = 0; i < lidars.size(); ++i) {
      while (next_scan_s[i] <= t + 1e-9) {
        const auto scan_start = std::chrono::steady_clock::now();
        const drivers::AcquireResult r = lidars[i]->acquire(sim_stamp(next_scan_s[i]), buffer);
        scans_s +=
            std::chrono::duration<double>(std::chrono::steady_clock::now() - scan_start).count();
        BatchHeader h;
        h.sequence = sequence[i]++;
        h.stamp_ns = r.stamp_ns;
        h.point_count = r.point_count;
        h.sensor_index = static_cast<std::uint16_t>(i);
        h.kind = SensorKind::kLidar2D;
        pipeline.add_batch(h, std::span<const ObstaclePoint>(buffer).first(r.point_count));
        next_scan_s[i] += 1.0 / rig.lidars[i].rate_hz;
      }
    }
    SimCycle c;
    c.index = ++cycles;
    c.t_s = t;
    c.stamp_ns = sim_stamp(t);
    c.true_pose = world.robot_pose(t);
    c.odometry_pose = rig.odometry_noise ? odometry.pose(t) : c.true_pose;
    c.motion = have_odometry ? relative_motion(last_odometry, c.odometry_pose) : Pose2D{};
    last_odometry = c.odometry_pose;
    have_odometry = true;
    pipeline.finish(c.stamp_ns, c.motion);
    c.pipeline_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() - scans_s;
    on_cycle(c);
  }
  return cycles;
}

}  // namespace safetrack::eval
