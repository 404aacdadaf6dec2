#pragma once
// Close-range 3D distance: the filtered depth points of a cycle are kept in a PCL octree
// (pcl::octree::OctreePointCloudSearch, hidden here), and the minimum distance from each monitored
// manipulator link (its collision primitives, grown by padding_m) to any obstacle point is
// computed each cycle.
//
// Only points within max_distance_m of the monitored links' padded bounding box are inserted;
// distances beyond max_distance_m are reported as +infinity. Per primitive of a link, three
// octree nearest-neighbour searches (from its centre and the ends of its longest axis) give an
// upper bound u on the distance; then only the octree leaves whose bounding sphere comes within
// r = min(u, max_distance_m, best so far) of the padded primitive have their points examined.
// The result is exact (it equals the brute-force minimum), not an approximation.
//
// Not thread-safe. set_points() allocates (PCL octree nodes); compute() reuses its buffers.
#include <cstddef>
#include <limits>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "safetrack/core/expected.hpp"
#include "safetrack/core/param_archive.hpp"
#include "safetrack/core/robot_model.hpp"
#include "safetrack/core/types.hpp"
#include "safetrack/depth/primitives.hpp"

namespace safetrack::depth {

struct LinkDistanceParams {
  double padding_m{0.02};            ///< links grown by this [m]
  double max_distance_m{1.5};        ///< farther points are not looked at [m]
  double octree_resolution_m{0.05};  ///< leaf size of the octree [m]

  template <typename Archive>
  void serialize(Archive& a) {
    a("padding_m", padding_m, Bounds{0.0, 0.5}, "links are enlarged by this [m]");
    a("max_distance_m", max_distance_m, Bounds{0.05, 10.0, Bounds::kOpenMin},
      "points farther from every link are ignored [m]");
    a("octree_resolution_m", octree_resolution_m, Bounds{0.005, 1.0}, "octree leaf size [m]");
  }
};

struct LinkDistance {
  std::size_t link{0};                                         ///< link index in the model
  double distance_m{std::numeric_limits<double>::infinity()};  ///< to the padded link, 0 inside
  ObstaclePoint closest{};  ///< the nearest obstacle point (valid if distance is finite)
};

class LinkDistanceMonitor {
 public:
  /// Monitors the named links (each must exist and have collision geometry).
  static Expected<LinkDistanceMonitor, std::string> create(const robot::RobotModel& model,
                                                           std::span<const std::string> link_names,
                                                           const LinkDistanceParams& params = {});

  LinkDistanceMonitor(LinkDistanceMonitor&&) noexcept;
  LinkDistanceMonitor& operator=(LinkDistanceMonitor&&) noexcept;
  ~LinkDistanceMonitor();

  /// Replaces the octree's content by the points near the monitored links (base frame).
  void set_points(std::span<const ObstaclePoint> points,
                  std::span<const Eigen::Isometry3d> link_poses);
  /// Minimum distance per monitored link (out has link_count() entries, in create() order).
  /// @return false if a span has the wrong size.
  bool compute(std::span<const Eigen::Isometry3d> link_poses, std::span<LinkDistance> out);

  std::size_t link_count() const;
  std::size_t points_in_octree() const;
  std::span<const Primitive> primitives() const;

 private:
  struct Impl;
  explicit LinkDistanceMonitor(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace safetrack::depth
