#pragma once
// The Kinect v1 depth camera as a daemon sensor (docs/drivers/kinect.md). Each acquire() takes at
// most one depth frame and turns it into obstacle points in the base frame:
//   libfreenect 11-bit depth -> mm (depth::KinectCamera) -> self-filter against the robot model
//   at the last joint positions received (set_joint_input(); the home pose, all joints 0, until
//   one arrives or without an input) -> height band -> reduction grid (depth::SelfFilter) -> one
//   point per occupied cell with at least min_points_per_cell pixels, at the cell centre and the
//   cell's highest point.
// One point per cell keeps a batch at a few hundred points instead of ~100k pixels; the fusion
// grid re-bins them (its cells should not be finer than filter.grid_resolution_m).
//
// Close range (close_range.enabled, with a robot model): every kept point of the frame (not the
// reduced cells) goes into a depth::LinkDistanceMonitor and the exact minimum distance from the
// monitored links to them is reported in AcquireResult::close_range_min_distance_m and
// last_close_range(). Points within filter.padding_m of the robot are removed by the self-filter
// first, so an obstacle touching a link is seen as robot there. The octree build allocates.
//
// Robot misfit: every batch carries the frame's removed robot pixels and the robot pixels that do
// not fit the model (left in filter.residual_band_m, or removed only thanks to the padding:
// depth::SelfFilter), for the daemon's run-time calibration check.
//
// Joint positions: the driver takes the newest value of its input each frame and keeps using the
// last one it got; how old it is is not checked here (the daemon's fusion thread makes stale joint
// states a fail-safe cause).
//
// Frames are stamped with the host monotonic time at which they were taken from libfreenect.
// Stuck (identical to the previous), all-invalid and wrong-size frames give no batch and are
// counted as malformed. A libfreenect error (unplugged camera, end of a replay) closes the camera;
// it is reopened after reopen_min_s, doubling up to reopen_max_s while opening fails.
//
// Camera source: libfreenect in the daemon's sensor thread, or, with replay_path set, a child
// process (the pump, safetrack-kinect-pump) that replays that fakenect recording and writes the
// depth frames to a pipe: fakenect serves one recording per process, so two replayed cameras
// need two processes. A camera of `process: separate` runs this whole driver in its own
// safetrack-driver process instead (fakenect loaded there, replay_path cleared): no pump.
#include <sys/types.h>

#include <cstdint>
#include <filesystem>
#include <limits>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Geometry>

#include "safetrack/core/expected.hpp"
#include "safetrack/core/robot_model.hpp"
#include "safetrack/depth/kinect_camera.hpp"
#include "safetrack/depth/link_distance.hpp"
#include "safetrack/depth/self_filter.hpp"
#include "safetrack/drivers/joint_positions.hpp"
#include "safetrack/drivers/kinect/kinect_params.hpp"
#include "safetrack/drivers/lidar_scan.hpp"
#include "safetrack/drivers/sensor_driver.hpp"

namespace safetrack::drivers::kinect {

/// Optical frame (z forward, x right, y down) of a camera at `mount` tilted down by `pitch_rad`,
/// in the base frame.
Eigen::Isometry3d base_T_optical(const SensorMount& mount, double pitch_rad);

/// Pump pipe protocol: a header then kKinectWidth x kKinectHeight u16 depth [mm], per frame.
struct PumpFrameHeader {
  std::uint32_t magic{kPumpMagic};
  std::uint32_t device_timestamp{0};
  static constexpr std::uint32_t kPumpMagic = 0x544E4B53;  // "SKNT"
};

struct KinectDriverCounters {
  std::uint64_t frames{0};                    ///< depth frames received
  std::uint64_t no_data{0};                   ///< acquire() calls without a new frame
  std::uint64_t stuck{0};                     ///< frames identical to the previous one
  std::uint64_t all_invalid{0};               ///< frames without a single valid pixel
  std::uint64_t wrong_size{0};                ///< frames of another size (or a broken pump stream)
  std::uint64_t open_failures{0};             ///< failed opens (camera missing, pump not started)
  std::uint64_t lost{0};                      ///< open cameras lost (libfreenect error, pump exit)
  std::uint64_t cells_dropped{0};             ///< occupied cells beyond max_cells or the slot
  std::uint64_t last_points{0};               ///< points of the last batch
  std::uint64_t joint_updates{0};             ///< joint positions taken from the input and used
  std::uint64_t joint_updates_rejected{0};    ///< taken but ignored: wrong count or not finite
  std::uint64_t last_robot_pixels{0};         ///< pixels of the last frame removed as robot
  std::uint64_t last_kept_pixels{0};          ///< pixels of the last frame kept as obstacles
  std::uint64_t last_robot_misfit_pixels{0};  ///< robot pixels left or off the model, last frame
  /// Forward kinematics (on a joint update) + self-filter + reduction time of the last frame.
  std::uint64_t last_cost_ns{0};
  std::uint64_t last_close_range_cost_ns{0};  ///< octree build + distances, the last frame
};

/// The close-range distance of the last processed frame, for logs.
struct KinectCloseRange {
  MonoTimeNs stamp_ns{0};  ///< the frame's stamp; 0 = none computed yet
  /// As AcquireResult::close_range_min_distance_m: NaN = not computed, +inf = nothing within
  /// close_range.max_distance_m.
  float min_distance_m{std::numeric_limits<float>::quiet_NaN()};
  std::string_view link;    ///< nearest monitored link; empty unless min_distance_m is finite
  ObstaclePoint closest{};  ///< the obstacle point nearest to it (base frame)
};

class KinectDriver final : public SensorDriver {
 public:
  /// Loads the robot model from `urdf` (must have collision geometry) and sizes every buffer.
  /// Nothing is opened here: the first acquire() opens the camera (or starts the pump). Empty
  /// `urdf`: no self-filter and no close-range distance. Errors: the URDF, an unknown or
  /// geometry-less link in close_range.links.
  static Expected<std::unique_ptr<KinectDriver>, std::string> create(
      const KinectParams& params, const SensorMount& mount, const std::filesystem::path& urdf,
      double rate_hz);
  /// Same, with a model already loaded.
  static Expected<std::unique_ptr<KinectDriver>, std::string> create(const KinectParams& params,
                                                                     const SensorMount& mount,
                                                                     robot::RobotModel model,
                                                                     double rate_hz);
  ~KinectDriver() override;
  KinectDriver(const KinectDriver&) = delete;
  KinectDriver& operator=(const KinectDriver&) = delete;

  /// Joint positions to self-filter (and measure distances) with, read in the sensor thread;
  /// must outlive the driver. Call before the sensor thread starts. Null: the home pose forever.
  void set_joint_input(JointPositionsInput* input) noexcept { joint_input_ = input; }

  SensorKind kind() const override { return SensorKind::kDepth3D; }
  AcquireResult acquire(MonoTimeNs now_ns, std::span<ObstaclePoint> out) override;
  /// What acquire() does with a frame it took (joint update, self-filter, reduction, close
  /// range), on a given frame: for tests and tools without a camera. `depth_mm`: 640 x 480 mm.
  AcquireResult process_frame(MonoTimeNs stamp_ns, std::span<const std::uint16_t> depth_mm,
                              std::span<ObstaclePoint> out);
  DriverCounters counters() const override { return counters_; }
  const KinectDriverCounters& kinect_counters() const { return kc_; }
  const Eigen::Isometry3d& base_T_camera() const { return base_T_camera_; }
  /// The last error (open failure, lost camera), for logs; empty if none.
  const std::string& last_error() const { return last_error_; }
  /// The close-range distance of the last processed frame.
  const KinectCloseRange& last_close_range() const { return last_close_range_; }
  /// Names of the monitored links (empty: close range off or nothing to monitor).
  std::span<const std::string> close_range_links() const { return close_range_links_; }
  /// Link poses of the last processed frame (the home pose before any joint update).
  std::span<const Eigen::Isometry3d> link_poses() const { return link_poses_; }
  const robot::RobotModel& model() const { return model_; }

 private:
  /// `r` with the condition of cause `f`, which is held from now on.
  AcquireResult report(AcquireResult r, SensorFault f);
  /// `r` with the cause held.
  AcquireResult report(AcquireResult r) const;
  KinectDriver(const KinectParams& params, const SensorMount& mount, robot::RobotModel model,
               double rate_hz, std::vector<std::string> close_range_links,
               std::optional<depth::LinkDistanceMonitor> close_range);
  bool is_open() const;
  bool open(MonoTimeNs now_ns);
  void close(MonoTimeNs now_ns, std::string why);
  /// kFrame / kNoFrame / kError like KinectCamera::poll, from whichever source is open.
  depth::KinectCamera::Poll poll_frame(int timeout_ms);
  depth::KinectCamera::Poll poll_pump(int timeout_ms);
  /// Forward kinematics of a newer joint-position value, if one arrived and fits the model.
  void update_link_poses();
  /// Minimum distance from the monitored links to `points`; fills last_close_range_.
  void measure_close_range(MonoTimeNs stamp_ns, std::span<const ObstaclePoint> points);

  KinectParams params_;
  Eigen::Isometry3d base_T_camera_;
  robot::RobotModel model_;
  std::vector<Eigen::Isometry3d> link_poses_;
  JointPositionsInput* joint_input_{nullptr};
  std::vector<std::string> close_range_links_;
  depth::SelfFilter filter_;
  std::optional<depth::LinkDistanceMonitor> close_range_;  ///< empty: not computed
  std::vector<depth::LinkDistance> link_distances_;        ///< per monitored link, last frame
  KinectCloseRange last_close_range_;
  int poll_timeout_ms_{10};
  std::vector<std::uint16_t> depth_mm_;
  std::unique_ptr<depth::KinectCamera> camera_;
  // Pump child process.
  pid_t pump_pid_{-1};
  int pump_fd_{-1};
  std::vector<std::uint8_t> pump_buf_;  ///< header + one frame
  std::size_t pump_fill_{0};
  // Reopen schedule.
  MonoTimeNs next_open_ns_{0};
  double backoff_s_{0.0};
  bool was_open_{false};
  std::string last_error_;
  DriverCounters counters_;
  /// The cause reported with every result, until a good frame clears it.
  SensorFault reported_{SensorFault::kNone};
  KinectDriverCounters kc_;
};

}  // namespace safetrack::drivers::kinect
