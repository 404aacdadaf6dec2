#pragma once
// The daemon's wiring, nav2 on_configure style: configure() parses nothing (the config is already
// validated) but creates every ring, driver, DDS entity and buffer, and fails before any thread
// runs; start() spawns the threads; the hot loops only move data.
#include <spdlog/logger.h>

#include <atomic>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "inputs.hpp"
#include "safetrack/core/expected.hpp"
#include "safetrack/core/fusion_cycle.hpp"
#include "safetrack/core/prediction.hpp"
#include "safetrack/core/safety_decision.hpp"
#include "safetrack/core/safety_policy.hpp"
#include "safetrack/daemon/config.hpp"
#include "safetrack/daemon/watchdog.hpp"
#include "safetrack/drivers/kinect/kinect_driver.hpp"
#include "safetrack/drivers/sensor_driver.hpp"
#include "safetrack/drivers/sim/sim_world.hpp"
#include "safetrack/ipc/can/can_safety_link.hpp"
#include "safetrack/ipc/dds/dds.hpp"
#include "safetrack/ipc/latest_value.hpp"
#include "safetrack/ipc/shm_ring.hpp"
#include "sensor_report.hpp"
#include "snapshot.hpp"

namespace safetrack::daemon {

/// Counters a sensor thread shares with the fusion thread (relaxed atomics: statistics only).
struct SensorThreadCounters {
  std::atomic<std::uint64_t> driver_faults{0};  ///< DriverCounters::faults (every fault event)
  // The driver's condition after its last acquire(): drivers::SensorCondition and SensorFault
  // as numbers, and the fault's detail (sFA code, status bytes). The fail-safe policy reads the
  // condition; health and the log name all three.
  std::atomic<std::uint8_t> condition{0};
  std::atomic<std::uint8_t> fault{0};
  std::atomic<std::uint32_t> fault_detail{0};
  std::atomic<std::uint64_t> truncated{0};
  /// acquire() calls without a batch (also the wake-ups on a partial telegram).
  std::atomic<std::uint64_t> no_data{0};
  std::atomic<std::uint64_t> driver_malformed{0};    ///< DriverCounters::malformed (telegrams)
  std::atomic<std::uint64_t> driver_reconnects{0};   ///< DriverCounters::reconnects
  std::atomic<std::uint64_t> telegrams{0};           ///< DriverCounters::telegrams
  std::atomic<std::uint64_t> dropped_superseded{0};  ///< DriverCounters::dropped_superseded
  /// Batches the driver delivered while the ring had no free slot (lost; the ring's own
  /// dropped_full counts refused claims, also those of calls that delivered nothing).
  std::atomic<std::uint64_t> dropped_ring_full{0};
  // Depth cameras only (KinectDriverCounters).
  std::atomic<std::uint64_t> depth_stuck{0};           ///< frames identical to the previous one
  std::atomic<std::uint64_t> depth_all_invalid{0};     ///< frames without a valid pixel
  std::atomic<std::uint64_t> depth_wrong_size{0};      ///< frames of another size
  std::atomic<std::uint64_t> depth_lost{0};            ///< cameras lost (unplug, replay end)
  std::atomic<std::uint64_t> depth_joint_rejected{0};  ///< joint updates the driver ignored
  std::atomic<std::uint64_t> depth_frame_cost_ns{0};   ///< self-filter + reduction, last frame
  std::atomic<std::uint64_t> depth_close_range_cost_ns{0};  ///< close range, last frame
};

/// The robot model of config.urdf with its meshes (nothing without a urdf), checked for what the
/// daemon handles. A failure is a configuration error: `--check-config` runs it too.
Expected<std::optional<robot::RobotModel>, std::string> load_configured_robot_model(
    const Config& config);

class Daemon {
 public:
  /// Creates everything the daemon needs. Nothing runs yet. `robot_model` is the result of
  /// load_configured_robot_model(config).
  /// @return a message naming what could not be created.
  static Expected<std::unique_ptr<Daemon>, std::string> configure(
      const Config& config, std::shared_ptr<spdlog::logger> logger,
      std::optional<robot::RobotModel> robot_model);
  ~Daemon();
  Daemon(const Daemon&) = delete;
  Daemon& operator=(const Daemon&) = delete;

  /// Spawns the sensor, fusion and publisher threads (and the CAN sender). When one cannot be
  /// created, stops and joins those already running and names the thread.
  Status<std::string> start();
  /// Main thread: waits for SIGINT/SIGTERM (or the configured duration), sends READY=1 once the
  /// safety output is live (the fusion loop has decided once, whatever it decided) and pings the
  /// systemd watchdog while the fusion loop beats, then stops every thread.
  /// @return the process exit code.
  int run_until_stopped();
  /// Stops and joins every thread; logs the final counters. Idempotent.
  void stop();

 private:
  struct Sensor {
    SensorConfig config;
    std::uint16_t index{0};  ///< position in the configured sensor list
    std::unique_ptr<drivers::SensorDriver> driver;
    std::optional<ipc::ShmRing> ring;
    SensorThreadCounters counters;
    std::uint64_t malformed{0};  ///< fusion thread only
    std::uint64_t batches{0};    ///< fusion thread only
    bool seen{false};            ///< a batch was admitted since start (fusion thread only)
    /// Batches refused for a stamp ahead of the clock (fusion thread only).
    std::uint64_t stamps_refused{0};
    MonoTimeNs last_stamp_ns{0};  ///< newest admitted batch, clamped to its arrival (fusion)
    double close_range_m{std::numeric_limits<double>::quiet_NaN()};  ///< fusion thread only
    /// Depth cameras: the run-time calibration check over its batches (fusion thread only).
    CalibrationCheck calibration;
    /// The driver as a Kinect, for its own counters (null for other sensors).
    const drivers::kinect::KinectDriver* kinect{nullptr};
    std::thread thread;
  };

  Daemon(const Config& config, std::shared_ptr<spdlog::logger> logger);
  /// Keeps the robot model and builds the arm envelope from it (part of configure()).
  void use_robot_model(std::optional<robot::RobotModel> model);
  /// DDS input readers and handoffs (part of configure()).
  Status<std::string> configure_inputs();
  void sensor_loop(Sensor& sensor);
  void fusion_loop();
  void publisher_loop();
  /// Takes odometry, joint states and plans from DDS and hands the newest of each on.
  void inputs_loop();
  /// Publishes joint positions to the fusion thread and every depth camera.
  void publish_joint_positions(const drivers::JointPositions& positions);
  struct CanSeen {
    std::uint64_t errors{0};  ///< error frames + send errors last reported
    MonoTimeNs until_ns{0};   ///< report them until then
  };
  /// Health messages about the CAN link: bus state, silent cycles, errors (publisher thread).
  void add_can_messages(MonoTimeNs now_ns, CanSeen& seen, ipc::dds::HealthSample& health) const;
  /// The condition sensor `sensor`'s thread stored last (any thread).
  SensorReport sensor_report(std::size_t sensor) const;
  /// A sensor's state as health and the log say it, e.g. "stale: no batch for 812 ms".
  std::string sensor_state_text(std::size_t sensor, const SensorSnapshot& s,
                                MonoTimeNs now_ns) const;
  /// The same without the driver's cause.
  std::string sensor_state_plain(std::size_t sensor, const SensorSnapshot& s,
                                 MonoTimeNs now_ns) const;
  /// One line naming a sensor's batches refused for a stamp ahead of the clock.
  std::string stamps_ahead_message(std::size_t sensor, const SensorSnapshot& s) const;
  /// One line naming a depth camera's bad-frame counts.
  std::string depth_problems(std::size_t sensor) const;
  /// Health messages naming every active fail-safe cause of the snapshot.
  void add_cause_messages(const SnapshotView& s, ipc::dds::HealthSample& health) const;
  /// Health messages about odometry, joint states and the plan.
  void add_input_messages(const SnapshotHeader& h, ipc::dds::HealthSample& health) const;

  Config config_;
  std::shared_ptr<spdlog::logger> log_;
  std::optional<sim::SimWorld> world_;
  MonoTimeNs epoch_ns_{0};  ///< scenario time 0, and the time the daemon started
  std::vector<std::unique_ptr<Sensor>> sensors_;
  std::optional<FusionCycle> fusion_;
  std::optional<ipc::ShmRing> snapshots_;  ///< fusion -> publisher, in-process
  std::optional<ipc::dds::DdsContext> dds_;
  std::optional<ipc::dds::TrackWriter> track_writer_;
  std::optional<ipc::dds::HealthWriter> health_writer_;
  std::optional<ipc::dds::SafetyCommandWriter> safety_writer_;
  std::optional<Predictor> predictor_;
  std::optional<SafetyDecision> decision_;
  std::unique_ptr<ipc::can::CanSafetyLink> can_link_;  ///< null when safety.can is disabled
  std::optional<robot::RobotModel> robot_model_;       ///< from config.urdf, if any
  std::optional<ArmEnvelope> arm_envelope_;  ///< with the robot model; the decision copies it
  // DDS inputs (readers exist only for enabled dds inputs) and their handoffs.
  std::optional<ipc::dds::OdometryReader> odometry_reader_;
  std::optional<ipc::dds::JointStateReader> joint_reader_;
  std::optional<ipc::dds::PlanReader> plan_reader_;
  std::unique_ptr<ipc::LatestValue<OdometryInput>> odometry_in_;    ///< inputs -> fusion
  std::unique_ptr<ipc::LatestValue<PlanInput>> plan_in_;            ///< inputs -> fusion
  std::unique_ptr<drivers::JointPositionsInput> joints_to_fusion_;  ///< inputs -> fusion
  std::vector<std::unique_ptr<drivers::JointPositionsInput>> joints_to_cameras_;
  InputCounters odometry_counters_;
  InputCounters joint_counters_;
  InputCounters plan_counters_;
  std::thread inputs_thread_;
  std::vector<std::string> assumptions_;
  FusionHeartbeat heartbeat_;
  std::atomic<bool> stop_requested_{false};
  std::atomic<std::uint64_t> snapshots_published_{0};  ///< wakes the publisher
  std::thread fusion_thread_;
  std::thread publisher_thread_;
  bool started_{false};
  bool stopped_{false};
};

}  // namespace safetrack::daemon
