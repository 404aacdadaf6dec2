#include "safetrack/depth/link_distance.hpp"

#include <pcl/octree/octree_search.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <algorithm>
#include <cmath>

namespace safetrack::depth {

struct LinkDistanceMonitor::Impl {
  LinkDistanceParams params;
  std::size_t link_count_model{0};
  std::vector<std::size_t> links;     ///< monitored link indices
  std::vector<Primitive> primitives;  ///< of the monitored links
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud{new pcl::PointCloud<pcl::PointXYZ>};
  pcl::octree::OctreePointCloudSearch<pcl::PointXYZ> octree;
  /// The octree's leaves, flattened at set_points(): bounding sphere and their points.
  struct Leaf {
    Eigen::Vector3d centre;
    double radius;
    std::uint32_t begin;
    std::uint32_t end;
  };
  std::vector<Leaf> leaves;
  std::vector<pcl::index_t> leaf_points;
  pcl::Indices nn_index;
  std::vector<float> nn_sqr;

  explicit Impl(const LinkDistanceParams& p) : params(p), octree(p.octree_resolution_m) {}

  /// Axis-aligned bounds (base frame) of a primitive grown by `grow` on every side.
  static void world_bounds(const Eigen::Isometry3d& base_T_shape, const Eigen::Vector3d& half,
                           double grow, Eigen::Vector3d& lo, Eigen::Vector3d& hi) {
    const Eigen::Vector3d extent = base_T_shape.linear().cwiseAbs() * half;
    lo = base_T_shape.translation() - extent - Eigen::Vector3d::Constant(grow);
    hi = base_T_shape.translation() + extent + Eigen::Vector3d::Constant(grow);
  }
};

LinkDistanceMonitor::LinkDistanceMonitor(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
LinkDistanceMonitor::LinkDistanceMonitor(LinkDistanceMonitor&&) noexcept = default;
LinkDistanceMonitor& LinkDistanceMonitor::operator=(LinkDistanceMonitor&&) noexcept = default;
LinkDistanceMonitor::~LinkDistanceMonitor() = default;

Expected<LinkDistanceMonitor, std::string> LinkDistanceMonitor::create(
    const robot::RobotModel& model, std::span<const std::string> link_names,
    const LinkDistanceParams& params) {
  using U = Unexpected<std::string>;
  if (!(params.octree_resolution_m > 0.0) || !(params.max_distance_m > 0.0) ||
      !(params.padding_m >= 0.0)) {
    return U{"link distance: resolution and max distance must be positive, padding >= 0"};
  }
  auto impl = std::make_unique<Impl>(params);
  impl->link_count_model = model.link_count();
  for (const auto& name : link_names) {
    const int li = model.link_index(name);
    if (li < 0) return U{"link distance: unknown link '" + name + "'"};
    if (model.links()[static_cast<std::size_t>(li)].collisions.empty()) {
      return U{"link distance: link '" + name + "' has no collision geometry"};
    }
    impl->links.push_back(static_cast<std::size_t>(li));
  }
  impl->primitives = make_primitives(model, impl->links);
  impl->cloud->reserve(640 * 480);
  return LinkDistanceMonitor(std::move(impl));
}

std::size_t LinkDistanceMonitor::link_count() const {
  return impl_->links.size();
}
std::size_t LinkDistanceMonitor::points_in_octree() const {
  return impl_->cloud->size();
}
std::span<const Primitive> LinkDistanceMonitor::primitives() const {
  return impl_->primitives;
}

void LinkDistanceMonitor::set_points(std::span<const ObstaclePoint> points,
                                     std::span<const Eigen::Isometry3d> link_poses) {
  Impl& m = *impl_;
  m.octree.deleteTree();
  m.cloud->clear();
  m.leaves.clear();
  m.leaf_points.clear();
  if (link_poses.size() != m.link_count_model || m.primitives.empty()) return;
  // Region of interest: the padded primitives' bounds grown by the largest distance of interest.
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  for (const Primitive& p : m.primitives) {
    Eigen::Vector3d a;
    Eigen::Vector3d b;
    Impl::world_bounds(link_poses[p.link] * p.link_T_shape, p.half,
                       m.params.padding_m + m.params.max_distance_m, a, b);
    lo = lo.cwiseMin(a);
    hi = hi.cwiseMax(b);
  }
  const Eigen::Vector3f lof = lo.cast<float>();
  const Eigen::Vector3f hif = hi.cast<float>();
  for (const ObstaclePoint& q : points) {
    if (q.x_m >= lof.x() && q.x_m <= hif.x() && q.y_m >= lof.y() && q.y_m <= hif.y() &&
        q.z_m >= lof.z() && q.z_m <= hif.z()) {
      m.cloud->push_back(pcl::PointXYZ(q.x_m, q.y_m, q.z_m));
    }
  }
  if (m.cloud->empty()) return;
  m.octree.setInputCloud(m.cloud);
  m.octree.defineBoundingBox(lo.x(), lo.y(), lo.z(), hi.x(), hi.y(), hi.z());
  m.octree.addPointsFromInputCloud();
  m.leaves.clear();
  m.leaf_points.clear();
  for (auto it = m.octree.leaf_depth_begin(); it != m.octree.leaf_depth_end(); ++it) {
    Eigen::Vector3f vmin;
    Eigen::Vector3f vmax;
    m.octree.getVoxelBounds(it, vmin, vmax);
    const auto& idx = it.getLeafContainer().getPointIndicesVector();
    const auto begin = static_cast<std::uint32_t>(m.leaf_points.size());
    m.leaf_points.insert(m.leaf_points.end(), idx.begin(), idx.end());
    m.leaves.push_back({(0.5F * (vmin + vmax)).cast<double>(),
                        0.5 * static_cast<double>((vmax - vmin).norm()), begin,
                        static_cast<std::uint32_t>(m.leaf_points.size())});
  }
}

bool LinkDistanceMonitor::compute(std::span<const Eigen::Isometry3d> link_poses,
                                  std::span<LinkDistance> out) {
  Impl& m = *impl_;
  if (link_poses.size() != m.link_count_model || out.size() != m.links.size()) return false;
  for (std::size_t k = 0; k < m.links.size(); ++k) out[k] = LinkDistance{m.links[k]};
  if (m.cloud->empty()) return true;
  const double pad = m.params.padding_m;
  const double max_d = m.params.max_distance_m;
  for (std::size_t k = 0; k < m.links.size(); ++k) {
    LinkDistance& best = out[k];
    for (const Primitive& p : m.primitives) {
      if (p.link != m.links[k]) continue;
      const Eigen::Isometry3d base_T_shape = link_poses[p.link] * p.link_T_shape;
      const Eigen::Isometry3d shape_T_base = base_T_shape.inverse();
      // Upper bound first: the nearest cloud points to the primitive's centre and to the two
      // ends of its longest axis (octree nearest-neighbour searches) are at some padded distance
      // u from the primitive, so the minimum is <= u. Every point within r = min(u, max_d, best) of
      // the padded primitive lies in its bounds grown by pad + r: one box search over those gives
      // the exact minimum.
      double r = std::min(max_d, best.distance_m);
      int axis = 0;
      p.half.maxCoeff(&axis);
      for (const double s : {0.0, -1.0, 1.0}) {
        const Eigen::Vector3d c = base_T_shape * (s * p.half[axis] * Eigen::Vector3d::Unit(axis));
        m.nn_index.clear();
        m.nn_sqr.clear();
        if (m.octree.nearestKSearch(
                pcl::PointXYZ(static_cast<float>(c.x()), static_cast<float>(c.y()),
                              static_cast<float>(c.z())),
                1, m.nn_index, m.nn_sqr) < 1) {
          continue;
        }
        const pcl::PointXYZ& q = (*m.cloud)[static_cast<std::size_t>(m.nn_index[0])];
        const Eigen::Vector3d ps = shape_T_base * Eigen::Vector3d(q.x, q.y, q.z);
        r = std::min(r, std::max(distance_to_primitive(p, ps) - pad, 0.0));
      }
      // Leaves whose bounding sphere is farther than r cannot hold a nearer point.
      for (const Impl::Leaf& leaf : m.leaves) {
        const double lower =
            distance_to_primitive(p, shape_T_base * leaf.centre) - leaf.radius - pad;
        if (lower > r) continue;
        for (std::uint32_t k = leaf.begin; k < leaf.end; ++k) {
          const pcl::PointXYZ& q = (*m.cloud)[static_cast<std::size_t>(m.leaf_points[k])];
          const Eigen::Vector3d ps = shape_T_base * Eigen::Vector3d(q.x, q.y, q.z);
          const double d = std::max(distance_to_primitive(p, ps) - pad, 0.0);
          if (d <= r && d < best.distance_m) {
            best.distance_m = d;
            best.closest = ObstaclePoint{q.x, q.y, q.z};
          }
        }
      }
    }
  }
  return true;
}

}  // namespace safetrack::depth
