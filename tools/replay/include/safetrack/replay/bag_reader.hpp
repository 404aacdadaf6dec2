#pragma once
// Reads what safetrack-replay and safetrack-eval --rosbag need from a ROS 1 bag (Debian's
// librosbag-storage-dev, no ROS runtime): the LaserScan and Odometry topics chosen by the user,
// /tf and /tf_static, and optionally a ground-truth topic of leg_tracker/Person. Messages are
// decoded by ros_messages.hpp; one that does not decode is counted and skipped.
//
// Times: `record_ns` is the bag's record time of a message, `stamp_ns` its header stamp, both
// ROS time in int64 nanoseconds (seconds since the Unix epoch * 1e9 + nanoseconds).
#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "safetrack/core/expected.hpp"
#include "safetrack/replay/ros_messages.hpp"

namespace safetrack::replay {

struct BagTopics {
  std::string scan;          ///< sensor_msgs/LaserScan
  std::string odometry;      ///< nav_msgs/Odometry; empty: none (robot assumed still)
  std::string ground_truth;  ///< leg_tracker/Person; empty: not read
  bool read_tf{true};        ///< /tf and /tf_static
};

struct BagScan {
  std::int64_t record_ns{0};
  LaserScanMsg msg;
};
struct BagOdometry {
  std::int64_t record_ns{0};
  OdometryMsg msg;
};
struct BagTransform {
  std::int64_t record_ns{0};
  bool is_static{false};  ///< from /tf_static
  TransformMsg msg;
};
struct BagLabel {
  std::int64_t record_ns{0};
  PersonMsg msg;
};

/// Messages of one topic: decoded and kept, or malformed (did not decode) and skipped.
struct TopicCount {
  std::uint64_t messages{0};
  std::uint64_t malformed{0};
};

struct BagContents {
  std::vector<BagScan> scans;         ///< in record order
  std::vector<BagOdometry> odometry;  ///< in record order
  std::vector<BagTransform> transforms;
  std::vector<BagLabel> labels;              ///< in record order
  std::map<std::string, TopicCount> counts;  ///< per topic read
};

/// Reads the bag. @return an error naming the problem for a file that is no bag, a chosen topic
/// the bag lacks (naming the topics it has) or one of another message type.
Expected<BagContents, std::string> read_bag(const std::filesystem::path& file,
                                            const BagTopics& topics);

/// The planar pose of frame `child` in frame `parent` from the bag's transforms (the first
/// message of each edge, /tf_static or /tf), following the chain child -> ... -> parent.
struct PlanarMount {
  double x_m{0.0};
  double y_m{0.0};
  double z_m{0.0};
  double yaw_rad{0.0};
};
Expected<PlanarMount, std::string> lookup_mount(const std::vector<BagTransform>& transforms,
                                                const std::string& parent,
                                                const std::string& child);

}  // namespace safetrack::replay
