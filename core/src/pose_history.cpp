#include "safetrack/core/pose_history.hpp"

#include <algorithm>
#include <cmath>

namespace safetrack {

Pose2D interpolate_pose(const Pose2D& a, const Pose2D& b, double f) {
  return {a.x_m + f * (b.x_m - a.x_m), a.y_m + f * (b.y_m - a.y_m),
          wrap_angle(a.yaw_rad + f * wrap_angle(b.yaw_rad - a.yaw_rad))};
}

PoseHistory::PoseHistory(std::size_t capacity, double max_extrapolation_s)
    : samples_(std::max<std::size_t>(capacity, 2)),
      max_extrapolation_s_(std::isfinite(max_extrapolation_s) ? std::max(max_extrapolation_s, 0.0)
                                                              : 0.0) {}

bool PoseHistory::push(MonoTimeNs stamp_ns, const Pose2D& T_odom_base) {
  const bool finite = std::isfinite(T_odom_base.x_m) && std::isfinite(T_odom_base.y_m) &&
                      std::isfinite(T_odom_base.yaw_rad);
  if (!finite || (size_ > 0 && stamp_ns <= newest().stamp_ns)) {
    ++refused_;
    return false;
  }
  if (size_ == samples_.size()) {
    first_ = (first_ + 1) % samples_.size();
    --size_;
  }
  samples_[(first_ + size_) % samples_.size()] = {stamp_ns, T_odom_base};
  ++size_;
  return true;
}

void PoseHistory::clear() {
  first_ = 0;
  size_ = 0;
}

std::optional<Pose2D> PoseHistory::pose_at(MonoTimeNs stamp_ns) const {
  if (size_ == 0) return std::nullopt;
  if (stamp_ns <= at(0).stamp_ns) return at(0).pose;
  const PoseSample& last = newest();
  if (stamp_ns >= last.stamp_ns) {
    if (size_ < 2) return last.pose;
    const PoseSample& before = at(size_ - 2);
    const auto lead_max_ns = static_cast<MonoTimeNs>(max_extrapolation_s_ * 1e9);
    const MonoTimeNs t = std::min(stamp_ns, last.stamp_ns + lead_max_ns);
    const double f = static_cast<double>(t - before.stamp_ns) /
                     static_cast<double>(last.stamp_ns - before.stamp_ns);
    return interpolate_pose(before.pose, last.pose, f);
  }
  // Binary search for the first sample after stamp_ns: at(hi - 1) <= stamp_ns < at(hi).
  std::size_t lo = 0;
  std::size_t hi = size_ - 1;
  while (hi - lo > 1) {
    const std::size_t mid = lo + (hi - lo) / 2;
    if (at(mid).stamp_ns <= stamp_ns) {
      lo = mid;
    } else {
      hi = mid;
    }
  }
  const PoseSample& a = at(lo);
  const PoseSample& b = at(hi);
  const double f =
      static_cast<double>(stamp_ns - a.stamp_ns) / static_cast<double>(b.stamp_ns - a.stamp_ns);
  return interpolate_pose(a.pose, b.pose, f);
}

}  // namespace safetrack
