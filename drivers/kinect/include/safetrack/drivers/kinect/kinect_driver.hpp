#pragma once
// The Kinect v1 depth camera as a daemon sensor (docs/drivers/kinect.md). Each acquire() takes at
// most one depth frame and turns it into obstacle points in the base frame:
//   libfreenect 11-bit depth -> mm (depth::KinectCamera) -> self-filter against the robot model
//   at its home pose (all joint positions 0: the joint-states input is not wired to drivers yet)
//   -> height band -> reduction grid (depth::SelfFilter) -> one point per occupied cell with at
//   least min_points_per_cell pixels, at the cell centre and the cell's highest point.
// One point per cell keeps a batch at a few hundred points instead of ~100k pixels; the fusion
// grid re-bins them (its cells should not be finer than filter.grid_resolution_m).
//
// Frames are stamped with the host monotonic time at which they were taken from libfreenect.
// Stuck (identical to the previous), all-invalid and wrong-size frames give no batch and are
// counted as malformed. A libfreenect error (unplugged camera, end of a replay) closes the camera;
// it is reopened after reopen_min_s, doubling up to reopen_max_s while opening fails.
//
// Camera source: libfreenect in the daemon's sensor thread, or, with replay_path set, a child
// process (the pump, safetrack-kinect-pump) that replays that fakenect recording and writes the
// depth frames to a pipe: fakenect serves one recording per process, so two replayed cameras
// need two processes.
#include <sys/types.h>

#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "safetrack/core/expected.hpp"
#include "safetrack/core/robot_model.hpp"
#include "safetrack/depth/kinect_camera.hpp"
#include "safetrack/depth/self_filter.hpp"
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
  std::uint64_t frames{0};         ///< depth frames received
  std::uint64_t no_data{0};        ///< acquire() calls without a new frame
  std::uint64_t stuck{0};          ///< frames identical to the previous one
  std::uint64_t all_invalid{0};    ///< frames without a single valid pixel
  std::uint64_t wrong_size{0};     ///< frames of another size (or a broken pump stream)
  std::uint64_t open_failures{0};  ///< failed opens (camera missing, pump not started)
  std::uint64_t lost{0};           ///< open cameras lost (libfreenect error, pump exit)
  std::uint64_t cells_dropped{0};  ///< occupied cells beyond max_cells or the slot
  std::uint64_t last_points{0};    ///< points of the last batch
  std::uint64_t last_cost_ns{0};   ///< conversion + filter + reduction time of the last frame
};

class KinectDriver final : public SensorDriver {
 public:
  /// Loads the robot model from `urdf` (must have collision geometry) and sizes every buffer.
  /// Nothing is opened here: the first acquire() opens the camera (or starts the pump).
  static Expected<std::unique_ptr<KinectDriver>, std::string> create(
      const KinectParams& params, const SensorMount& mount, const std::filesystem::path& urdf,
      double rate_hz);
  /// Same, with a model already loaded.
  static std::unique_ptr<KinectDriver> create(const KinectParams& params, const SensorMount& mount,
                                              robot::RobotModel model, double rate_hz);
  ~KinectDriver() override;
  KinectDriver(const KinectDriver&) = delete;
  KinectDriver& operator=(const KinectDriver&) = delete;

  SensorKind kind() const override { return SensorKind::kDepth3D; }
  AcquireResult acquire(MonoTimeNs now_ns, std::span<ObstaclePoint> out) override;
  DriverCounters counters() const override { return counters_; }
  const KinectDriverCounters& kinect_counters() const { return kc_; }
  const Eigen::Isometry3d& base_T_camera() const { return base_T_camera_; }
  /// The last error (open failure, lost camera), for logs; empty if none.
  const std::string& last_error() const { return last_error_; }

 private:
  KinectDriver(const KinectParams& params, const SensorMount& mount, robot::RobotModel model,
               double rate_hz);
  bool is_open() const;
  bool open(MonoTimeNs now_ns);
  void close(MonoTimeNs now_ns, std::string why);
  /// kFrame / kNoFrame / kError like KinectCamera::poll, from whichever source is open.
  depth::KinectCamera::Poll poll_frame(int timeout_ms);
  depth::KinectCamera::Poll poll_pump(int timeout_ms);
  AcquireResult process(MonoTimeNs stamp_ns, std::span<ObstaclePoint> out);

  KinectParams params_;
  Eigen::Isometry3d base_T_camera_;
  robot::RobotModel model_;
  std::vector<Eigen::Isometry3d> link_poses_;
  depth::SelfFilter filter_;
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
  KinectDriverCounters kc_;
};

}  // namespace safetrack::drivers::kinect
