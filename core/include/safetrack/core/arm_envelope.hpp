#pragma once
// The manipulator's outline in the plane, for the safety decision: one disc per collision shape
// of every link that a movable joint moves (the arm, the camera mounts), bounding the shape's
// box seen from above, grown by padding_m. The base footprint covers the platform itself; the
// discs add what reaches beyond it (an arm stretched over the edge). The same shapes bound the
// speed of the arm's fastest point (point_speed_bound), the arm's part of v_r in the decision.
//
// Pure and deterministic; allocates only in the constructor.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstddef>
#include <span>
#include <vector>

#include "safetrack/core/param_archive.hpp"
#include "safetrack/core/robot_model.hpp"

namespace safetrack {

/// A disc in the robot base frame [m].
struct RobotDisc {
  Eigen::Vector2d centre{Eigen::Vector2d::Zero()};
  double radius_m{0.0};
};

struct ArmEnvelopeParams {
  bool enabled{true};
  double padding_m{0.05};

  template <typename Archive>
  void serialize(Archive& a) {
    a("enabled", enabled, kAny,
      "sweep the arm's links (from the urdf, along the plan's joint positions, else at the "
      "current ones) with the footprint, and add the arm's speed to v_r; false = footprint "
      "only");
    a("padding_m", padding_m, Bounds{0.0, 1.0}, "the arm's discs are grown by this [m]");
  }
};

class ArmEnvelope {
 public:
  ArmEnvelope(const robot::RobotModel& model, const ArmEnvelopeParams& params);

  /// Discs compute() writes.
  std::size_t disc_count() const { return shapes_.size(); }
  /// Entries of a positions or velocities span: the robot model's joints.
  std::size_t joint_count() const { return model_->joint_count(); }
  const robot::RobotModel& model() const { return *model_; }
  /// The discs at joint positions `positions` (by joint index, joint_count() entries).
  /// @return false, writing nothing, if a span has the wrong size.
  bool compute(std::span<const double> positions, std::span<RobotDisc> out);
  /// An upper bound of the horizontal speed, relative to the base, of every point of every
  /// shape, at joint positions `positions` moving with joint velocities `velocities` (by joint
  /// index): max over shapes of |v_xy(shape centre)| + |w_link| * (centre to farthest corner),
  /// the padding moving rigidly with the shape [m/s]. 0 without shapes; NaN if a span has the
  /// wrong size or a value is not finite (never a speed that looks safe).
  double point_speed_bound(std::span<const double> positions, std::span<const double> velocities);

 private:
  struct Shape {
    std::size_t link{0};
    Eigen::Isometry3d origin;  ///< shape frame in the link frame
    Eigen::Vector3d min;       ///< bounds in the shape frame
    Eigen::Vector3d max;
    double half_diagonal_m{0.0};  ///< centre to farthest corner, 3D
  };
  const robot::RobotModel* model_;
  double padding_m_{0.0};
  std::vector<Shape> shapes_;
  std::vector<Eigen::Isometry3d> link_poses_;
  std::vector<robot::LinkVelocity> link_velocities_;
};

}  // namespace safetrack
