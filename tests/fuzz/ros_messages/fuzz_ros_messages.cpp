// Fuzz target of the ROS 1 message decoders safetrack-replay reads bags with
// (tools/replay/src/ros_messages.cpp): every decoder on the same bytes.
//
// Properties: no crash, no undefined behaviour and no allocation beyond the input (an array is
// never larger than the bytes that would hold it); what decodes has finite geometry.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>

#include "fuzz_check.hpp"
#include "safetrack/replay/ros_messages.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace r = safetrack::replay;
  const std::span<const std::uint8_t> bytes(data, size);
  if (const auto scan = r::decode_laser_scan(bytes)) {
    SAFETRACK_FUZZ_CHECK((scan->ranges.size() + scan->intensities.size()) * sizeof(float) <= size);
    SAFETRACK_FUZZ_CHECK(std::isfinite(scan->angle_min) && std::isfinite(scan->angle_increment));
    SAFETRACK_FUZZ_CHECK(scan->header.frame_id.size() <= size);
  }
  if (const auto odo = r::decode_odometry(bytes)) {
    SAFETRACK_FUZZ_CHECK(std::isfinite(odo->x_m) && std::isfinite(odo->y_m));
    SAFETRACK_FUZZ_CHECK(std::isfinite(odo->yaw_rad));
    SAFETRACK_FUZZ_CHECK(size >= 2 * 36 * sizeof(double));
  }
  if (const auto tf = r::decode_tf_message(bytes)) {
    SAFETRACK_FUZZ_CHECK(tf->size() * 7 * sizeof(double) <= size);
    for (const r::TransformMsg& t : *tf) {
      SAFETRACK_FUZZ_CHECK(std::isfinite(t.translation[0]) && std::isfinite(t.rotation[3]));
      const auto& q = t.rotation;
      SAFETRACK_FUZZ_CHECK(std::isfinite(r::yaw_of_quaternion(q[0], q[1], q[2], q[3])));
    }
  }
  if (const auto person = r::decode_person(bytes)) {
    SAFETRACK_FUZZ_CHECK(size == 7 * sizeof(double) + sizeof(std::uint32_t));
    SAFETRACK_FUZZ_CHECK(std::isfinite(person->x_m) && std::isfinite(person->y_m));
  }
  return 0;
}
