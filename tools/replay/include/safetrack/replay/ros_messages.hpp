#pragma once
// Bounds-checked decoders of the ROS 1 messages safetrack-replay reads from a bag, from the
// serialized bytes of one message (ROS 1 wire format: little-endian, strings and arrays with a
// uint32 length prefix).
//
// Why not Debian's generated message headers (libsensor-msgs-dev, libnav-msgs-dev,
// libtf2-msgs-dev with roscpp_serialization)? They install and work without a ROS runtime, but
// their deserializers resize every array to the length the bytes claim before checking it against
// the buffer: a malformed message in a bag can make them allocate gigabytes. These decoders check
// every length against the bytes left first, so a malformed message is an error (counted and
// skipped by the bag reader), never an allocation or a crash.
#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace safetrack::replay {

/// std_msgs/Header.
struct RosHeader {
  std::uint32_t seq{0};
  std::int64_t stamp_ns{0};  ///< stamp.sec * 1e9 + stamp.nsec
  std::string frame_id;
};

/// sensor_msgs/LaserScan.
struct LaserScanMsg {
  RosHeader header;
  float angle_min{0.0F};        ///< [rad], ROS convention: 0 forward, counter-clockwise
  float angle_max{0.0F};        ///< [rad]
  float angle_increment{0.0F};  ///< [rad]
  float time_increment{0.0F};   ///< time between beams [s]
  float scan_time{0.0F};        ///< time between scans [s]
  float range_min{0.0F};        ///< [m]
  float range_max{0.0F};        ///< [m]
  std::vector<float> ranges;
  std::vector<float> intensities;
};

/// The planar part of nav_msgs/Odometry (covariances are read past, not kept).
struct OdometryMsg {
  RosHeader header;
  std::string child_frame_id;
  double x_m{0.0};  ///< pose.pose.position in header.frame_id (odom)
  double y_m{0.0};
  double yaw_rad{0.0};  ///< of pose.pose.orientation
  double vx_mps{0.0};   ///< twist.twist.linear in child_frame_id (base)
  double vy_mps{0.0};
  double wz_radps{0.0};
};

/// geometry_msgs/TransformStamped.
struct TransformMsg {
  RosHeader header;  ///< frame_id: the parent frame
  std::string child_frame_id;
  std::array<double, 3> translation{};
  std::array<double, 4> rotation{0.0, 0.0, 0.0, 1.0};  ///< quaternion x, y, z, w
};

/// leg_tracker/Person: geometry_msgs/Pose pose + uint32 id (no header).
struct PersonMsg {
  double x_m{0.0};
  double y_m{0.0};
  std::uint32_t id{0};
};

/// Each returns nothing when the bytes are too short, a length runs past the end, or bytes are
/// left over after the message.
std::optional<LaserScanMsg> decode_laser_scan(std::span<const std::uint8_t> bytes);
std::optional<OdometryMsg> decode_odometry(std::span<const std::uint8_t> bytes);
/// tf2_msgs/TFMessage: its transforms.
std::optional<std::vector<TransformMsg>> decode_tf_message(std::span<const std::uint8_t> bytes);
std::optional<PersonMsg> decode_person(std::span<const std::uint8_t> bytes);

/// Yaw of a unit quaternion (rotation about z) [rad].
double yaw_of_quaternion(double x, double y, double z, double w);

/// ROS datatypes and MD5 sums (as stored in a bag's connection header) of the decoded messages.
inline constexpr std::string_view kLaserScanType = "sensor_msgs/LaserScan";
inline constexpr std::string_view kLaserScanMd5 = "90c7ef2dc6895d81024acba2ac42f369";
inline constexpr std::string_view kOdometryType = "nav_msgs/Odometry";
inline constexpr std::string_view kOdometryMd5 = "cd5e73d190d741a2f92e81eda573aca7";
inline constexpr std::string_view kTfMessageType = "tf2_msgs/TFMessage";
inline constexpr std::string_view kTfMessageMd5 = "94810edda583a504dfda3829e70d7eec";
/// The old tf/tfMessage has the same layout.
inline constexpr std::string_view kTfOldType = "tf/tfMessage";
inline constexpr std::string_view kPersonType = "leg_tracker/Person";

}  // namespace safetrack::replay
