#pragma once
// Sensor hosting: one sensor's driver, its rate/deadline loop and the writing of its shm ring.
// The same code runs in two places (sensors[].process): a sensor thread of safetrackd
// (in_daemon) or the main thread of a `safetrack-driver --sensor NAME` process (separate). Either
// way the fusion thread only sees the ring; the driver's condition and counters travel beside it
// as DriverStatusRecords in a small status ring ("<sensor>.status"), so that health names a
// separate driver's causes like an in-daemon one's.
#include <spdlog/logger.h>

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <string_view>

#include "safetrack/core/expected.hpp"
#include "safetrack/core/robot_model.hpp"
#include "safetrack/core/types.hpp"
#include "safetrack/daemon/config.hpp"
#include "safetrack/drivers/joint_positions.hpp"
#include "safetrack/drivers/kinect/kinect_driver.hpp"
#include "safetrack/drivers/sensor_driver.hpp"
#include "safetrack/drivers/sim/sim_world.hpp"
#include "safetrack/ipc/shm_ring.hpp"

namespace safetrack::daemon {

/// Counters a sensor's host shares with the fusion thread (relaxed atomics: statistics only).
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

/// The counters of SensorThreadCounters as one plain record, for the status ring of a separate
/// driver process. Untrusted on the reading side: see apply_status_record().
struct DriverStatusRecord {
  static constexpr std::uint32_t kMagic = 0x53545244;  // "DRTS"
  static constexpr std::uint32_t kVersion = 1;
  std::uint32_t magic{kMagic};
  std::uint32_t version{kVersion};
  std::uint64_t sequence{0};  ///< 1, 2, ... per record the driver process wrote
  MonoTimeNs stamp_ns{0};     ///< when the record was taken (host monotonic)
  std::uint8_t condition{0};
  std::uint8_t fault{0};
  std::uint16_t sensor_index{0};
  std::uint32_t fault_detail{0};
  std::uint64_t driver_faults{0};
  std::uint64_t truncated{0};
  std::uint64_t no_data{0};
  std::uint64_t driver_malformed{0};
  std::uint64_t driver_reconnects{0};
  std::uint64_t telegrams{0};
  std::uint64_t dropped_superseded{0};
  std::uint64_t dropped_ring_full{0};
  std::uint64_t depth_stuck{0};
  std::uint64_t depth_all_invalid{0};
  std::uint64_t depth_wrong_size{0};
  std::uint64_t depth_lost{0};
  std::uint64_t depth_joint_rejected{0};
  std::uint64_t depth_frame_cost_ns{0};
  std::uint64_t depth_close_range_cost_ns{0};
};
static_assert(std::is_trivially_copyable_v<DriverStatusRecord>);

/// A snapshot of `counters` as a record (sequence and stamp left to the caller).
DriverStatusRecord status_record_of(const SensorThreadCounters& counters,
                                    std::uint16_t sensor_index);
/// Stores a record read from a status ring into `counters` if it is one: the right size, magic,
/// version and sensor index. The condition and fault are stored as they are (decoded fail-closed
/// by decode_sensor_report). @return false (nothing stored) for anything else.
bool apply_status_record(std::span<const std::byte> bytes, std::uint16_t sensor_index,
                         SensorThreadCounters& counters);

/// "/safetrack.<robot_id>.<channel>": the one naming of the daemon's segments, shared by the
/// daemon and the driver processes.
std::string ring_name(std::string_view robot_id, std::string_view channel);
/// The status ring's channel of a sensor: "<sensor>.status" (sensor names have no dots).
std::string status_channel(std::string_view sensor_name);
/// Slots of a status ring: the consumer keeps only the newest record.
inline constexpr std::size_t kStatusRingCapacity = 4;
inline constexpr std::size_t kStatusRingSlotBytes = 256;
static_assert(sizeof(DriverStatusRecord) <= kStatusRingSlotBytes);
/// Permission bits of every segment a sensor's producer creates: owner writes, the group (the
/// tools, a consumer of another user in that group) reads, nobody else.
inline constexpr mode_t kSensorSegmentMode = 0640;

/// Whether the simulated world's time 0 is CLOCK_MONOTONIC 0 instead of the process's start:
/// when a simulated sensor runs in its own process, every process must simulate the same world
/// at the same instant.
bool shares_scenario_epoch(const Config& config);
/// Monotonic time of scenario time 0 for a process that started at `process_start_ns`:
/// simulation.epoch_ns when set, else 0 when shares_scenario_epoch(), else the start.
MonoTimeNs scenario_epoch_ns(const Config& config, MonoTimeNs process_start_ns);

/// What a driver may need from its process.
struct DriverResources {
  const sim::SimWorld* world{nullptr};            ///< the simulated world (sim sensors)
  const robot::RobotModel* robot_model{nullptr};  ///< config.urdf's model, if loaded
  MonoTimeNs epoch_ns{0};                         ///< scenario time 0 (sim sensors)
  /// Called for a depth camera when joint states are an input: the input it follows (owned by
  /// the caller); unset: the camera keeps the home pose.
  std::function<drivers::JointPositionsInput*(std::uint32_t joint_count)> joint_input;
};

/// A sensor's driver, built and not yet connected (the first acquire() connects).
struct BuiltDriver {
  std::unique_ptr<drivers::SensorDriver> driver;
  /// The driver as a Kinect, for its own counters (null for other sensors).
  const drivers::kinect::KinectDriver* kinect{nullptr};
  /// The device in words ("127.0.0.1:2112", "replay rec/left"), empty for simulated sensors.
  std::string device;
};

/// Builds the driver of config.sensors[index]. @return a message naming what failed.
Expected<BuiltDriver, std::string> build_sensor_driver(const Config& config, std::size_t index,
                                                       const DriverResources& resources);

/// Checks that a slot of config.sensors[index]'s ring holds its largest batch.
Status<std::string> check_slot_size(const Config& config, std::size_t index);

/// Creates the ring (or, with `status`, the status ring) of config.sensors[index] as its
/// producer: `role` kProducerConsumer in the daemon, kProducer in a driver process. A stale
/// segment of the same name is replaced (logged). @return a message naming the sensor and why.
Expected<ipc::ShmRing, std::string> create_sensor_ring(const Config& config, std::size_t index,
                                                       ipc::Role role, bool status,
                                                       spdlog::logger& log);

/// Runs one sensor: waits on the device (or the period), lets the driver write one scan straight
/// into a claimed ring slot, commits it with its BatchHeader, keeps the counters and the
/// producer's heartbeat, and (with a status ring) publishes the counters as records.
class SensorHost {
 public:
  struct Options {
    std::uint16_t index{0};                ///< position in the configured sensor list
    MonoTimeNs epoch_ns{0};                ///< the fault injection's time 0
    FaultInjectionConfig fault_injection;  ///< silence_sensor applies here
  };
  /// Everything referenced must outlive the host; the ring is this host's producer side.
  SensorHost(const SensorConfig& config, const Options& options, drivers::SensorDriver& driver,
             const drivers::kinect::KinectDriver* kinect, ipc::ShmRing& ring,
             SensorThreadCounters& counters, std::shared_ptr<spdlog::logger> log);
  /// A separate driver's status ring (producer); null: none (in the daemon the fusion thread
  /// reads the counters directly).
  void set_status_ring(ipc::ShmRing* status_ring) { status_ring_ = status_ring; }

  /// The loop, on the calling thread, until `stop` is set (checked at least once per period).
  /// Applies the sensor's thread policy first. Logs the receive -> commit latency at the end.
  void run(const std::atomic<bool>& stop);

 private:
  void publish_status(MonoTimeNs now);

  const SensorConfig& config_;
  Options options_;
  drivers::SensorDriver& driver_;
  const drivers::kinect::KinectDriver* kinect_;
  ipc::ShmRing& ring_;
  SensorThreadCounters& counters_;
  std::shared_ptr<spdlog::logger> log_;
  ipc::ShmRing* status_ring_{nullptr};
  std::uint64_t status_sequence_{0};
};

}  // namespace safetrack::daemon
