#pragma once
// A short history of the robot's odometry poses, so that each sensor batch can be placed at its
// own acquisition time: the base motion between two tracker updates is the motion between their
// two stamps, not between two fusion cycle starts.
//
// pose_at(t):
//   - between two samples: linear in x, y and (the shorter way round) yaw; odometry arrives at
//     50-100 Hz, so over one interval the base's motion is close to uniform;
//   - after the newest sample: extrapolated with the velocity of the newest two samples, for at
//     most max_extrapolation_s past the newest stamp, then held (odometry that stopped does not
//     move the robot on for ever; the safety policy judges odometry staleness separately);
//   - before the oldest sample: the oldest pose, held (the history is shorter than the span
//     asked for; capacity is chosen to cover max_batch_age_s at the odometry rate).
//
// Pure: no clocks, threads, I/O; a fixed-capacity ring allocated in the constructor, push() and
// pose_at() never allocate.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <vector>

#include "safetrack/core/pose2d.hpp"
#include "safetrack/core/types.hpp"

namespace safetrack {

struct PoseSample {
  MonoTimeNs stamp_ns{0};
  Pose2D pose;  ///< T_odom_base at stamp_ns
};

class PoseHistory {
 public:
  /// Keeps the newest `capacity` samples (at least 2).
  explicit PoseHistory(std::size_t capacity = 256, double max_extrapolation_s = 0.1);

  /// Adds the pose at `stamp_ns`. A stamp not after the newest one, or a non-finite pose, is
  /// refused (counted in refused()); a full history forgets its oldest sample.
  bool push(MonoTimeNs stamp_ns, const Pose2D& T_odom_base);
  /// Forgets every sample (a clock reset).
  void clear();

  /// The pose at `stamp_ns` (see above); nullopt when there is no sample.
  std::optional<Pose2D> pose_at(MonoTimeNs stamp_ns) const;

  bool empty() const { return size_ == 0; }
  std::size_t size() const { return size_; }
  std::size_t capacity() const { return samples_.size(); }
  /// The newest sample; only valid when not empty().
  const PoseSample& newest() const { return at(size_ - 1); }
  std::uint64_t refused() const { return refused_; }
  double max_extrapolation_s() const { return max_extrapolation_s_; }

 private:
  /// The i-th sample, 0 the oldest.
  const PoseSample& at(std::size_t i) const { return samples_[(first_ + i) % samples_.size()]; }

  std::vector<PoseSample> samples_;
  std::size_t first_{0};
  std::size_t size_{0};
  double max_extrapolation_s_{0.1};
  std::uint64_t refused_{0};
};

/// Linear between `a` and `b` at f (0: a, 1: b; beyond 1 extrapolates); yaw the shorter way.
Pose2D interpolate_pose(const Pose2D& a, const Pose2D& b, double f);

}  // namespace safetrack
