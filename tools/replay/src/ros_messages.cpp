#include "safetrack/replay/ros_messages.hpp"

#include <cmath>
#include <cstring>

namespace safetrack::replay {
namespace {

/// A cursor over the message bytes: every read checks the bytes left first.
class ByteReader {
 public:
  explicit ByteReader(std::span<const std::uint8_t> bytes) : bytes_(bytes) {}

  template <typename T>
  bool read(T& out) {
    if (failed_ || bytes_.size() - pos_ < sizeof(T)) return fail();
    std::memcpy(&out, bytes_.data() + pos_, sizeof(T));  // the wire format is little-endian
    pos_ += sizeof(T);
    return true;
  }
  bool skip(std::size_t n) {
    if (failed_ || bytes_.size() - pos_ < n) return fail();
    pos_ += n;
    return true;
  }
  bool read_string(std::string& out) {
    std::uint32_t n = 0;
    if (!read(n) || bytes_.size() - pos_ < n) return fail();
    out.assign(reinterpret_cast<const char*>(bytes_.data() + pos_), n);
    pos_ += n;
    return true;
  }
  /// A float32[] whose length is checked against the bytes left before anything is allocated.
  bool read_floats(std::vector<float>& out) {
    std::uint32_t n = 0;
    if (!read(n) || (bytes_.size() - pos_) / sizeof(float) < n) return fail();
    out.resize(n);
    std::memcpy(out.data(), bytes_.data() + pos_, std::size_t{n} * sizeof(float));
    pos_ += std::size_t{n} * sizeof(float);
    return true;
  }
  bool read_header(RosHeader& h) {
    std::uint32_t sec = 0;
    std::uint32_t nsec = 0;
    if (!read(h.seq) || !read(sec) || !read(nsec) || !read_string(h.frame_id)) return false;
    if (nsec >= 1'000'000'000U) return fail();
    h.stamp_ns = static_cast<std::int64_t>(sec) * 1'000'000'000 + nsec;
    return true;
  }
  /// geometry_msgs/Pose: position, orientation (x, y, z, w).
  bool read_pose(std::array<double, 3>& p, std::array<double, 4>& q) {
    for (double& v : p) {
      if (!read(v)) return false;
    }
    for (double& v : q) {
      if (!read(v)) return false;
    }
    return true;
  }
  std::size_t left() const { return bytes_.size() - pos_; }
  bool done() const { return !failed_ && pos_ == bytes_.size(); }

 private:
  bool fail() {
    failed_ = true;
    return false;
  }
  std::span<const std::uint8_t> bytes_;
  std::size_t pos_{0};
  bool failed_{false};
};

bool finite(std::span<const double> values) {
  for (double v : values) {
    if (!std::isfinite(v)) return false;
  }
  return true;
}

}  // namespace

double yaw_of_quaternion(double x, double y, double z, double w) {
  return std::atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z));
}

std::optional<LaserScanMsg> decode_laser_scan(std::span<const std::uint8_t> bytes) {
  ByteReader r(bytes);
  LaserScanMsg m;
  if (!r.read_header(m.header) || !r.read(m.angle_min) || !r.read(m.angle_max) ||
      !r.read(m.angle_increment) || !r.read(m.time_increment) || !r.read(m.scan_time) ||
      !r.read(m.range_min) || !r.read(m.range_max) || !r.read_floats(m.ranges) ||
      !r.read_floats(m.intensities) || !r.done()) {
    return std::nullopt;
  }
  const double geometry[] = {m.angle_min, m.angle_increment, m.time_increment, m.range_max};
  if (!finite(geometry)) return std::nullopt;
  return m;
}

std::optional<OdometryMsg> decode_odometry(std::span<const std::uint8_t> bytes) {
  ByteReader r(bytes);
  OdometryMsg m;
  std::array<double, 3> p{};
  std::array<double, 4> q{};
  std::array<double, 3> linear{};
  std::array<double, 3> angular{};
  if (!r.read_header(m.header) || !r.read_string(m.child_frame_id) || !r.read_pose(p, q) ||
      !r.skip(36 * sizeof(double))) {
    return std::nullopt;
  }
  for (double& v : linear) {
    if (!r.read(v)) return std::nullopt;
  }
  for (double& v : angular) {
    if (!r.read(v)) return std::nullopt;
  }
  if (!r.skip(36 * sizeof(double)) || !r.done() || !finite(p) || !finite(q) || !finite(linear) ||
      !finite(angular)) {
    return std::nullopt;
  }
  m.x_m = p[0];
  m.y_m = p[1];
  m.yaw_rad = yaw_of_quaternion(q[0], q[1], q[2], q[3]);
  m.vx_mps = linear[0];
  m.vy_mps = linear[1];
  m.wz_radps = angular[2];
  return m;
}

std::optional<std::vector<TransformMsg>> decode_tf_message(std::span<const std::uint8_t> bytes) {
  ByteReader r(bytes);
  std::uint32_t n = 0;
  // A transform takes at least 16 + 4 + 56 bytes: a count above what is left is malformed.
  constexpr std::size_t kMinTransformBytes = 16 + 4 + 7 * sizeof(double);
  if (!r.read(n) || r.left() / kMinTransformBytes < n) return std::nullopt;
  std::vector<TransformMsg> out(n);
  for (TransformMsg& t : out) {
    if (!r.read_header(t.header) || !r.read_string(t.child_frame_id) ||
        !r.read_pose(t.translation, t.rotation) || !finite(t.translation) || !finite(t.rotation)) {
      return std::nullopt;
    }
  }
  if (!r.done()) return std::nullopt;
  return out;
}

std::optional<PersonMsg> decode_person(std::span<const std::uint8_t> bytes) {
  ByteReader r(bytes);
  std::array<double, 3> p{};
  std::array<double, 4> q{};
  PersonMsg m;
  if (!r.read_pose(p, q) || !r.read(m.id) || !r.done() || !finite(p)) return std::nullopt;
  m.x_m = p[0];
  m.y_m = p[1];
  return m;
}

}  // namespace safetrack::replay
