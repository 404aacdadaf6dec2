#pragma once
// Settings of one Kinect v1 depth camera (the `kinect:` block of a sensor of type kinect, see
// docs/drivers/kinect.md). Header-only: the daemon's config loader uses it without libfreenect.
#include <cstddef>
#include <string>

#include "safetrack/core/param_archive.hpp"
#include "safetrack/depth/link_distance.hpp"
#include "safetrack/depth/self_filter.hpp"

namespace safetrack::drivers::kinect {

/// Pinhole intrinsics of the 640 x 480 depth image [px].
struct KinectIntrinsics {
  double fx{594.21};
  double fy{591.04};
  double cx{339.5};
  double cy{242.7};

  template <typename Archive>
  void serialize(Archive& a) {
    a("fx", fx, Bounds{1.0, 5000.0}, "focal length along image columns [px]");
    a("fy", fy, Bounds{1.0, 5000.0}, "focal length along image rows [px]");
    a("cx", cx, Bounds{0.0, 640.0}, "principal point column [px]");
    a("cy", cy, Bounds{0.0, 480.0}, "principal point row [px]");
  }
};

/// Close-range 3D distance of each frame: the self-filtered, height-banded points against the
/// monitored links' collision primitives (depth::LinkDistanceMonitor; its keys padding_m,
/// max_distance_m and octree_resolution_m sit directly in this block).
struct KinectCloseRangeParams : depth::LinkDistanceParams {
  bool enabled{true};  ///< only with a robot model (urdf); without one it is never computed
  /// Comma-separated link names (the config archive has no list of strings); empty = every link
  /// with collision geometry below a movable joint.
  std::string links;

  template <typename Archive>
  void serialize(Archive& a) {
    a("enabled", enabled, kAny,
      "compute the minimum distance from the monitored links to the frame's obstacle points "
      "each frame (needs urdf; without one it is never computed)");
    a("links", links, kAny,
      "monitored links, comma-separated (e.g. \"arm_link1, arm_link2\"); empty = every link with "
      "collision geometry that a movable joint moves (the arm, and pan/tilt mounts)");
    depth::LinkDistanceParams::serialize(a);
  }
};

struct KinectParams {
  int index{0};        ///< libfreenect device index (used when serial is empty)
  std::string serial;  ///< camera serial; empty = by index
  double pitch_deg{0.0};
  KinectIntrinsics intrinsics;
  depth::SelfFilterParams filter;
  int max_cells{2000};
  int min_points_per_cell{3};
  double reopen_min_s{0.5};
  double reopen_max_s{10.0};
  std::string replay_path;
  bool replay_loop{true};
  std::string fakenect_library_dir{"/usr/lib/x86_64-linux-gnu/fakenect"};
  std::string pump{"safetrack-kinect-pump"};
  KinectCloseRangeParams close_range;

  /// One point per occupied reduction cell, at most max_cells.
  std::size_t max_points_per_batch() const { return static_cast<std::size_t>(max_cells); }

  depth::CameraIntrinsics camera_intrinsics() const {
    return depth::CameraIntrinsics{640,           480,           intrinsics.fx,
                                   intrinsics.fy, intrinsics.cx, intrinsics.cy};
  }

  template <typename Archive>
  void serialize(Archive& a) {
    a("index", index, Bounds{0, 15}, "libfreenect device index, used when serial is empty");
    a("serial", serial, kAny, "camera serial number to open; empty = open by index");
    a("pitch_deg", pitch_deg, Bounds{-90.0, 90.0},
      "camera tilt below the horizontal (positive = looking down); position and heading are the "
      "sensor's mount [deg]");
    a.nested("intrinsics", intrinsics);
    a.nested("filter", filter);
    a("max_cells", max_cells, Bounds{1, 100000},
      "most occupied reduction cells sent per frame, one point each (at the cell centre, at the "
      "cell's highest point) [cells]");
    a("min_points_per_cell", min_points_per_cell, Bounds{1, 10000},
      "a reduction cell with fewer kept pixels is noise and not sent [pixels]");
    a("reopen_min_s", reopen_min_s, Bounds{0.01, 60.0},
      "first wait before reopening a lost camera; doubles per failure [s]");
    a("reopen_max_s", reopen_max_s, Bounds{0.01, 600.0}, "longest wait between reopens [s]");
    a("replay_path", replay_path, kAny,
      "fakenect recording to replay in a child process (the pump) instead of opening a camera "
      "in the daemon; empty = libfreenect in the daemon (relative to the working directory)");
    a("replay_loop", replay_loop, kAny,
      "replay_path: the pump starts the recording again at its end (Debian's fakenect stops "
      "there); false = the end is a lost camera");
    a("fakenect_library_dir", fakenect_library_dir, kAny,
      "folder of fakenect's libfreenect.so, put on the pump's LD_LIBRARY_PATH for replay_path");
    a("pump", pump, kAny,
      "the pump program run for replay_path (searched in PATH unless it contains a '/')");
    a.nested("close_range", close_range);
  }
};

}  // namespace safetrack::drivers::kinect
