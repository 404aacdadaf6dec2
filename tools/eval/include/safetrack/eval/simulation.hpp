#pragma once
// The simulated robot in process: run_simulation() drives a SimWorld's simulated lidars (at their
// own rates and phases, like the daemon's sensor threads) and odometry through a fusion pipeline
// at the fusion rate, and hands every finished cycle to the caller. No daemon, no DDS. The
// evaluation (run_scenario, evaluation.hpp) scores the cycles' tracks with CLEAR-MOT; the safety
// evaluation (tools/safety-eval) runs prediction and the safety decision on them.
//
// Per cycle k = 1, 2, ... at scenario time t = k / fusion_rate_hz (while t <= duration_s):
//  - pipeline.begin(); every lidar scan due by t, in sensor order, each stamped at its own
//    scenario time (first scan at the lidar's phase, then every 1 / rate_hz) into add_batch;
//  - the odometry pose at t (the true pose without odometry noise), and its motion since the last
//    cycle (identity at the first) as ego-motion: pipeline.finish(stamp(t), motion) (FusionCycle
//    takes that motion as uniform over the cycle to place each batch at its own stamp, and runs
//    one tracker update per batch; its tracks are at stamp(t));
//  - on_cycle(SimCycle).
// Lidar i's noise is seeded with seed + i, the odometry's with seed * 7919 + 17: the same seed
// gives the same run.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <vector>

#include "safetrack/core/expected.hpp"
#include "safetrack/core/fusion_cycle.hpp"
#include "safetrack/core/pose2d.hpp"
#include "safetrack/core/track.hpp"
#include "safetrack/drivers/sim/sim_odometry.hpp"
#include "safetrack/drivers/sim/sim_world.hpp"
#include "safetrack/eval/ground_truth.hpp"

namespace safetrack::eval {

/// What the simulation needs of a fusion pipeline: FusionCycle's interface.
class TrackingPipeline {
 public:
  virtual ~TrackingPipeline() = default;
  virtual void begin() = 0;
  virtual void add_batch(const BatchHeader& header, std::span<const ObstaclePoint> points) = 0;
  virtual void finish(MonoTimeNs stamp_ns, const Pose2D& T_prev_curr) = 0;
  virtual std::span<const Track> tracks() const = 0;
};

/// Any class with FusionCycle's interface and constructor as a TrackingPipeline.
template <typename Cycle>
class CyclePipeline final : public TrackingPipeline {
 public:
  template <typename Params>
  CyclePipeline(const Params& params, std::span<const std::size_t> max_points_per_sensor)
      : cycle_(params, max_points_per_sensor) {}
  void begin() override { cycle_.begin(); }
  void add_batch(const BatchHeader& h, std::span<const ObstaclePoint> p) override {
    cycle_.add_batch(h, p);
  }
  void finish(MonoTimeNs stamp_ns, const Pose2D& T_prev_curr) override {
    cycle_.finish(stamp_ns, T_prev_curr);
  }
  std::span<const Track> tracks() const override { return cycle_.tracks(); }
  Cycle& cycle() { return cycle_; }

 private:
  Cycle cycle_;
};

/// The simulated robot's sensors and rates.
struct SimRig {
  struct Lidar {
    LidarSpec spec;
    double rate_hz{15.0};
    double phase_s{0.0};  ///< first scan at this scenario time (sensor threads are not in phase)
  };
  std::vector<Lidar> lidars;
  double fusion_rate_hz{20.0};
  bool odometry_noise{true};  ///< false: odometry is the true pose
  sim::OdometryNoiseParams odometry;

  /// config/sim.yaml's robot: two 270 deg lidars at opposite corners, 541 beams, 20 m, 1 cm
  /// noise, 15 Hz, fusion at 20 Hz; with beam divergence 0.01 rad and odometry noise on.
  static SimRig demo_robot();
};

/// Monotonic time of scenario time 0 in a simulated run [ns].
inline constexpr MonoTimeNs kSimEpochNs = 1'000'000'000;
/// The monotonic stamp of scenario time `t_s` in a simulated run.
MonoTimeNs sim_stamp(double t_s);

/// The batch capacity of each of the rig's lidars (its beams, at least 1): what a pipeline for
/// run_simulation() is built for.
std::vector<std::size_t> max_points_per_sensor(const SimRig& rig);

struct SimulationParams {
  double duration_s{40.0};  ///< scenario time simulated [s]
  std::uint64_t seed{1};    ///< sensor noise and odometry noise
  SimRig rig{SimRig::demo_robot()};
};

/// One finished fusion cycle of a simulated run.
struct SimCycle {
  std::uint64_t index{0};  ///< 1 for the first cycle
  double t_s{0.0};         ///< scenario time [s]
  MonoTimeNs stamp_ns{0};  ///< sim_stamp(t_s): the stamp the pipeline finished with
  Pose2D true_pose;        ///< the robot's true pose at t (world frame)
  Pose2D odometry_pose;    ///< the odometry's pose at t (true_pose without odometry noise)
  Pose2D motion;           ///< odometry motion since the last cycle, given to the pipeline
  /// Wall time of this cycle in the pipeline (begin to finish, without simulating the scans) [s].
  double pipeline_s{0.0};
};

using CycleCallback = std::function<void(const SimCycle&)>;

/// Runs `world` with `params.rig` through `pipeline` (built for max_points_per_sensor(rig)) and
/// calls `on_cycle` after every cycle (see above).
/// @return the number of cycles run, or an error for a fusion or lidar rate <= 0 (nothing run).
Expected<std::uint64_t, std::string> run_simulation(const sim::SimWorld& world,
                                                    const SimulationParams& params,
                                                    TrackingPipeline& pipeline,
                                                    const CycleCallback& on_cycle);

}  // namespace safetrack::eval
