#include "safetrack/calibration/calibration.hpp"

#include <pcl/filters/voxel_grid.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/gicp.h>
#include <pcl/registration/icp.h>

#include <algorithm>
#include <cmath>
#include <ctime>
#include <limits>
#include <sstream>

#include <Eigen/Eigenvalues>

#include "safetrack/calibration/camera_frame.hpp"
#include "safetrack/depth/depth_sim.hpp"

namespace safetrack::calibration {
namespace {

using Cloud = pcl::PointCloud<pcl::PointXYZ>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Vector6d = Eigen::Matrix<double, 6, 1>;

double cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

Cloud::Ptr to_cloud(std::span<const Eigen::Vector3f> points) {
  auto cloud = std::make_shared<Cloud>();
  cloud->reserve(points.size());
  for (const auto& p : points) cloud->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
  return cloud;
}

Cloud::Ptr downsample(const Cloud::Ptr& in, double voxel_m) {
  if (voxel_m <= 0.0 || in->empty()) return in;
  auto out = std::make_shared<Cloud>();
  pcl::VoxelGrid<pcl::PointXYZ> grid;
  const auto leaf = static_cast<float>(voxel_m);
  grid.setLeafSize(leaf, leaf, leaf);
  grid.setInputCloud(in);
  grid.filter(*out);
  return out;
}

/// Points of `points` within `radius` of `reference` (nothing if the reference is empty).
std::vector<Eigen::Vector3f> crop_near(std::span<const Eigen::Vector3f> points,
                                       const Cloud::Ptr& reference, double radius) {
  std::vector<Eigen::Vector3f> kept;
  if (reference->empty()) return kept;
  // The reference's box grown by the radius first: most of a frame (floor, walls) is far away,
  // and a box test is much cheaper than a nearest-neighbour search.
  Eigen::Vector3f lo = Eigen::Vector3f::Constant(std::numeric_limits<float>::infinity());
  Eigen::Vector3f hi = -lo;
  for (const auto& p : *reference) {
    lo = lo.cwiseMin(p.getVector3fMap());
    hi = hi.cwiseMax(p.getVector3fMap());
  }
  lo.array() -= static_cast<float>(radius);
  hi.array() += static_cast<float>(radius);
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  tree.setInputCloud(reference);
  std::vector<int> index(1);
  std::vector<float> dist2(1);
  const double r2 = radius * radius;
  for (const auto& p : points) {
    if ((p.array() < lo.array()).any() || (p.array() > hi.array()).any()) continue;
    if (tree.nearestKSearch(pcl::PointXYZ(p.x(), p.y(), p.z()), 1, index, dist2) == 1 &&
        dist2[0] <= r2) {
      kept.push_back(p);
    }
  }
  return kept;
}

Cloud::Ptr concat(const std::vector<Cloud::Ptr>& parts, std::size_t skip) {
  auto out = std::make_shared<Cloud>();
  for (std::size_t k = 0; k < parts.size(); ++k) {
    if (k != skip) *out += *parts[k];
  }
  return out;
}

struct Registered {
  Eigen::Isometry3d transform{Eigen::Isometry3d::Identity()};
  bool converged{false};
};

/// Runs a configured PCL registration (ICP or GICP: same interface) from `guess`.
template <typename Method>
Registered run_registration(Method& method, const Cloud::Ptr& source, const Cloud::Ptr& target,
                            double radius, int max_iterations, const Eigen::Isometry3d& guess) {
  method.setInputSource(source);
  method.setInputTarget(target);
  method.setMaxCorrespondenceDistance(radius);
  method.setMaximumIterations(max_iterations);
  method.setTransformationEpsilon(1e-10);
  Cloud aligned;
  method.align(aligned, guess.matrix().cast<float>());
  Registered r;
  r.converged = method.hasConverged();
  r.transform.matrix() = method.getFinalTransformation().template cast<double>();
  // Re-orthonormalise: the float round trip leaves the rotation slightly off.
  const Eigen::Quaterniond q(r.transform.linear());
  r.transform.linear() = q.normalized().toRotationMatrix();
  return r;
}

Registered register_clouds(const Cloud::Ptr& source, const Cloud::Ptr& target, double radius,
                           const CalibrationParams& params, const Eigen::Isometry3d& guess) {
  if (params.method == Registration::kGicp) {
    pcl::GeneralizedIterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> gicp;
    gicp.setRotationEpsilon(1e-9);
    return run_registration(gicp, source, target, radius, params.max_iterations, guess);
  }
  pcl::IterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> icp;
  icp.setEuclideanFitnessEpsilon(1e-12);
  return run_registration(icp, source, target, radius, params.max_iterations, guess);
}

/// Translation and rotation vector of `delta`, as the six per-axis values.
AxisValues axis_values(const Eigen::Isometry3d& delta) {
  const Eigen::AngleAxisd aa(delta.linear());
  const Eigen::Vector3d w = aa.angle() * aa.axis();
  const Eigen::Vector3d t = delta.translation();
  return {t.x(), t.y(), t.z(), w.x(), w.y(), w.z()};
}

std::string mm(double m) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(1);
  s << m * 1000.0 << " mm";
  return s.str();
}

std::string deg(double rad) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(2);
  s << rad * 180.0 / M_PI << " deg";
  return s.str();
}

std::string seconds_text(double s) {
  std::ostringstream out;
  out.setf(std::ios::fixed);
  out.precision(2);
  out << s << " s CPU";
  return out.str();
}

/// Per-view clouds of one round.
struct Round {
  std::vector<Cloud::Ptr> sensor;     ///< cropped, downsampled (optical frame)
  std::vector<Cloud::Ptr> reference;  ///< downsampled (optical frame of the estimate)
  std::size_t pixels{0};              ///< sensor pixels within the radius, before downsampling
};

Round build_round(const CalibrationProblem& problem, std::span<const CalibrationView> views,
                  const std::vector<std::vector<Eigen::Vector3f>>& measured,
                  const std::vector<bool>& targets, const Eigen::Isometry3d& estimate,
                  double radius, const CalibrationParams& params) {
  // Coarse rounds need no fine clouds: a voxel of 1/20 of the radius, at least voxel_m.
  const double voxel = std::max(params.voxel_m, radius / 20.0);
  Round round;
  for (std::size_t k = 0; k < views.size(); ++k) {
    const Eigen::Isometry3d base_T_camera = views[k].link_poses[problem.mount_link] * estimate;
    const auto ref =
        visible_reference_cloud(*problem.model, views[k].link_poses, targets, base_T_camera,
                                problem.intrinsics, params.reference_stride, params.max_depth_m);
    Cloud::Ptr ref_cloud = downsample(to_cloud(ref), voxel);
    const auto kept = crop_near(measured[k], ref_cloud, radius);
    round.pixels += kept.size();
    round.sensor.push_back(downsample(to_cloud(kept), voxel));
    round.reference.push_back(std::move(ref_cloud));
  }
  return round;
}

/// Surface normals of `cloud` from each point's 12 nearest neighbours (zero where too few).
std::vector<Eigen::Vector3d> normals_of(const Cloud::Ptr& cloud,
                                        const pcl::KdTreeFLANN<pcl::PointXYZ>& tree) {
  std::vector<int> idx;
  std::vector<float> d2;
  std::vector<Eigen::Vector3d> normals(cloud->size(), Eigen::Vector3d::Zero());
  for (std::size_t i = 0; i < cloud->size(); ++i) {
    if (tree.nearestKSearch((*cloud)[i], 12, idx, d2) < 5) continue;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (int j : idx) mean += (*cloud)[static_cast<std::size_t>(j)].getVector3fMap().cast<double>();
    mean /= static_cast<double>(idx.size());
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (int j : idx) {
      const Eigen::Vector3d d =
          (*cloud)[static_cast<std::size_t>(j)].getVector3fMap().cast<double>() - mean;
      cov += d * d.transpose();
    }
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
    normals[i] = es.eigenvectors().col(0);
  }
  return normals;
}

/// Point-to-plane information matrix (translation, then rotation about the points' centroid)
/// and its conditioning: smallest / largest eigenvalue with the rotation rows scaled by the
/// points' RMS radius about the centroid (so metres and radians weigh alike). A plane or a
/// single cylinder leaves an axis free: conditioning near 0.
struct Information {
  Matrix6d matrix{Matrix6d::Zero()};
  double conditioning{0.0};
};

Information information(std::span<const Eigen::Vector3d> points,
                        std::span<const Eigen::Vector3d> normals) {
  Information info;
  if (points.empty()) return info;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& q : points) centroid += q;
  centroid /= static_cast<double>(points.size());
  double radius2 = 0.0;
  for (const auto& q : points) radius2 += (q - centroid).squaredNorm();
  const double scale = std::max(std::sqrt(radius2 / static_cast<double>(points.size())), 1e-3);
  Matrix6d scaled = Matrix6d::Zero();
  for (std::size_t i = 0; i < points.size(); ++i) {
    Vector6d j;
    j.head<3>() = normals[i];
    j.tail<3>() = (points[i] - centroid).cross(normals[i]);
    info.matrix += j * j.transpose();
    j.tail<3>() /= scale;
    scaled += j * j.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Matrix6d> eig(scaled);
  const double lmax = eig.eigenvalues().maxCoeff();
  info.conditioning = lmax > 0.0 ? std::max(eig.eigenvalues().minCoeff(), 0.0) / lmax : 0.0;
  return info;
}

Information reference_information(const Cloud::Ptr& target) {
  if (target->empty()) return {};
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  tree.setInputCloud(target);
  const std::vector<Eigen::Vector3d> normals = normals_of(target, tree);
  std::vector<Eigen::Vector3d> points;
  for (const auto& p : *target) points.push_back(p.getVector3fMap().cast<double>());
  return information(points, normals);
}

std::string conditioning_refusal(double conditioning, double bound) {
  std::ostringstream s;
  s << "ill-conditioned geometry: conditioning " << conditioning << " below " << bound
    << " (the robot surfaces in view do not fix every axis: add arm poses that show the arm from "
       "other sides or at other places in the view)";
  return s.str();
}

}  // namespace

std::vector<bool> target_links_for(const robot::RobotModel& model, std::size_t mount_link) {
  std::vector<bool> target(model.link_count(), true);
  const std::vector<bool> moved = model.links_moved_by_joints();
  // Walk from the mount link towards the root, dropping every moved link on the way.
  std::size_t link = mount_link;
  for (std::size_t guard = 0; guard <= model.link_count(); ++guard) {
    if (link < target.size() && moved[link]) target[link] = false;
    bool found = false;
    for (std::size_t j = 0; j < model.joint_count(); ++j) {
      if (model.joint_child(j) == link) {
        link = model.joint_parent(j);
        found = true;
        break;
      }
    }
    if (!found) break;
  }
  return target;
}

std::vector<Eigen::Vector3f> visible_reference_cloud(const robot::RobotModel& model,
                                                     std::span<const Eigen::Isometry3d> link_poses,
                                                     const std::vector<bool>& target_links,
                                                     const Eigen::Isometry3d& base_T_camera,
                                                     const depth::CameraIntrinsics& in, int stride,
                                                     double max_range_m) {
  std::vector<Eigen::Vector3f> points;
  if (stride < 1) return points;
  const int cols = (in.width + stride - 1) / stride;
  const int rows = (in.height + stride - 1) / stride;
  const auto n = static_cast<std::size_t>(cols) * static_cast<std::size_t>(rows);
  std::vector<float> depth_m(n);
  std::vector<std::int32_t> link(n);
  if (!depth::render_robot_links(model, link_poses, base_T_camera, in, stride, max_range_m, depth_m,
                                 link, target_links)) {
    return points;
  }
  std::size_t i = 0;
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c, ++i) {
      if (link[i] < 0) continue;
      const float z = depth_m[i];
      points.emplace_back(z * static_cast<float>((c * stride - in.cx) / in.fx),
                          z * static_cast<float>((r * stride - in.cy) / in.fy), z);
    }
  }
  return points;
}

std::vector<Eigen::Vector3f> back_project(std::span<const std::uint16_t> depth_mm,
                                          const depth::CameraIntrinsics& in, double min_depth_m,
                                          double max_depth_m) {
  std::vector<Eigen::Vector3f> points;
  const auto w = static_cast<std::size_t>(in.width);
  if (depth_mm.size() != w * static_cast<std::size_t>(in.height)) return points;
  for (std::size_t i = 0; i < depth_mm.size(); ++i) {
    const double z = depth_mm[i] * 0.001;
    if (depth_mm[i] == 0 || z < min_depth_m || z > max_depth_m) continue;
    const auto u = static_cast<double>(i % w);
    const auto v = static_cast<double>(i / w);
    points.emplace_back(static_cast<float>(z * (u - in.cx) / in.fx),
                        static_cast<float>(z * (v - in.cy) / in.fy), static_cast<float>(z));
  }
  return points;
}

CalibrationResult calibrate(const CalibrationProblem& problem,
                            std::span<const CalibrationView> views, const CalibrationParams& params,
                            const ProgressSink& progress) {
  const double started = cpu_seconds();
  CalibrationResult result;
  result.mount_T_camera = problem.mount_T_camera_initial;
  auto say = [&](const std::string& line) {
    if (progress) progress(line);
  };
  auto refuse = [&](std::string reason) {
    result.accepted = false;
    result.reason = std::move(reason);
    result.seconds = cpu_seconds() - started;
    return result;
  };
  if (problem.model == nullptr || views.empty() || params.schedule_m.empty()) {
    return refuse("no robot model, no arm pose or no radius schedule");
  }
  const std::size_t pixels = static_cast<std::size_t>(problem.intrinsics.width) *
                             static_cast<std::size_t>(problem.intrinsics.height);
  for (std::size_t k = 0; k < views.size(); ++k) {
    if (views[k].depth_mm.size() != pixels ||
        views[k].link_poses.size() != problem.model->link_count() ||
        problem.mount_link >= problem.model->link_count()) {
      return refuse("arm pose " + std::to_string(k + 1) +
                    ": frame size or link poses do not match the camera and the model");
    }
  }
  const std::vector<bool> targets = problem.target_links.empty()
                                        ? target_links_for(*problem.model, problem.mount_link)
                                        : problem.target_links;
  std::vector<std::vector<Eigen::Vector3f>> measured;
  for (const auto& v : views) {
    measured.push_back(
        back_project(v.depth_mm, problem.intrinsics, params.min_depth_m, params.max_depth_m));
  }

  const char* method = params.method == Registration::kGicp ? "GICP" : "ICP";
  Eigen::Isometry3d estimate = problem.mount_T_camera_initial;
  Eigen::Isometry3d before_last = estimate;
  Round round;
  Registered last;
  const std::size_t rounds = params.schedule_m.size();
  for (std::size_t r = 0; r < rounds; ++r) {
    const double radius = params.schedule_m[r];
    round = build_round(problem, views, measured, targets, estimate, radius, params);
    const Cloud::Ptr source = concat(round.sensor, views.size());
    const Cloud::Ptr target = concat(round.reference, views.size());
    result.sensor_points_per_view.clear();
    for (const auto& s : round.sensor) result.sensor_points_per_view.push_back(s->size());
    result.sensor_pixels = round.pixels;
    result.sensor_points = source->size();
    result.reference_points = target->size();
    if (round.pixels < params.min_arm_pixels) {
      return refuse("too few arm points: " + std::to_string(round.pixels) +
                    " depth pixels within " + mm(radius) + " of the arm model (need " +
                    std::to_string(params.min_arm_pixels) +
                    "); is the arm in the camera's view, and the initial guess within reach?");
    }
    if (r == 0) {
      // The geometry seen from the initial guess: refuse before registering what cannot fix
      // every axis (registration on a plane slides).
      const double c = reference_information(target).conditioning;
      if (c < params.min_conditioning) {
        result.conditioning = c;
        return refuse(conditioning_refusal(c, params.min_conditioning));
      }
    }
    last = register_clouds(source, target, radius, params, Eigen::Isometry3d::Identity());
    before_last = estimate;
    estimate = estimate * last.transform;
    const PoseError step = pose_error(Eigen::Isometry3d::Identity(), last.transform);
    say("round " + std::to_string(r + 1) + "/" + std::to_string(rounds) + ": " + method + " " +
        std::to_string(source->size()) + " sensor -> " + std::to_string(target->size()) +
        " reference points within " + mm(radius) + ", step " + mm(step.translation_m) + ", " +
        deg(step.rotation_rad) + (last.converged ? "" : " (not converged)") + ", " +
        seconds_text(cpu_seconds() - started));
  }
  result.mount_T_camera = estimate;
  result.align = problem.mount_T_camera_initial.inverse() * estimate;
  result.converged = last.converged;

  // Metrics on the last round's clouds, the source moved by the last registration.
  const double radius = params.schedule_m.back();
  const Cloud::Ptr source = concat(round.sensor, views.size());
  const Cloud::Ptr target = concat(round.reference, views.size());
  Cloud moved;
  pcl::transformPointCloud(*source, moved, last.transform.matrix().cast<float>());
  pcl::KdTreeFLANN<pcl::PointXYZ> target_tree;
  target_tree.setInputCloud(target);
  const std::vector<Eigen::Vector3d> normals = normals_of(target, target_tree);
  std::vector<int> idx;
  std::vector<float> d2;
  std::vector<Eigen::Vector3d> matched_points;
  std::vector<Eigen::Vector3d> matched_normals;
  double sum_d2 = 0.0;
  double sum_plane2 = 0.0;
  for (const auto& p : moved) {
    if (target_tree.nearestKSearch(p, 1, idx, d2) != 1 || d2[0] > radius * radius) continue;
    const auto ti = static_cast<std::size_t>(idx[0]);
    const Eigen::Vector3d q = p.getVector3fMap().cast<double>();
    sum_d2 += d2[0];
    const double plane = (q - (*target)[ti].getVector3fMap().cast<double>()).dot(normals[ti]);
    sum_plane2 += plane * plane;
    matched_points.push_back(q);
    matched_normals.push_back(normals[ti]);
  }
  const auto matched = static_cast<double>(matched_points.size());
  result.rms_m = matched > 0 ? std::sqrt(sum_d2 / matched) : 0.0;
  {  // Coverage of the visible reference by the aligned sensor points.
    pcl::KdTreeFLANN<pcl::PointXYZ> moved_tree;
    auto moved_ptr = std::make_shared<Cloud>(moved);
    std::size_t covered = 0;
    if (!moved_ptr->empty()) {
      moved_tree.setInputCloud(moved_ptr);
      for (const auto& p : *target) {
        if (moved_tree.nearestKSearch(p, 1, idx, d2) == 1 && d2[0] <= radius * radius) ++covered;
      }
    }
    result.fitness =
        target->empty() ? 0.0 : static_cast<double>(covered) / static_cast<double>(target->size());
  }
  const Information info = information(matched_points, matched_normals);
  result.conditioning = info.conditioning;
  if (matched > 6 && result.conditioning > 1e-12) {
    const double sigma2 = sum_plane2 / (matched - 6.0);
    const Matrix6d cov = sigma2 * info.matrix.inverse();
    for (int a = 0; a < 6; ++a) {
      result.hessian_sigma[static_cast<std::size_t>(a)] = std::sqrt(std::max(cov(a, a), 0.0));
    }
  }
  // Pose diversity: where the arm sat in the view, pose to pose.
  {
    std::vector<Eigen::Vector3d> centres;
    for (const auto& ref : round.reference) {
      if (ref->empty()) continue;
      Eigen::Vector3d c = Eigen::Vector3d::Zero();
      for (const auto& p : *ref) c += p.getVector3fMap().cast<double>();
      centres.push_back(c / static_cast<double>(ref->size()));
    }
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const auto& c : centres) mean += c;
    if (!centres.empty()) mean /= static_cast<double>(centres.size());
    double s = 0.0;
    for (const auto& c : centres) s += (c - mean).squaredNorm();
    result.pose_diversity_m =
        centres.empty() ? 0.0 : std::sqrt(s / static_cast<double>(centres.size()));
  }

  if (!result.converged) return refuse(std::string(method) + " did not converge");
  if (result.conditioning < params.min_conditioning) {
    return refuse(conditioning_refusal(result.conditioning, params.min_conditioning));
  }
  const PoseError correction = pose_error(problem.mount_T_camera_initial, estimate);
  if (correction.translation_m > params.max_correction_m ||
      correction.rotation_rad > params.max_correction_deg * M_PI / 180.0) {
    return refuse("result far from the initial guess: " + mm(correction.translation_m) + ", " +
                  deg(correction.rotation_rad) + " (bound " + mm(params.max_correction_m) + ", " +
                  deg(params.max_correction_deg * M_PI / 180.0) + ")");
  }
  if (params.leave_one_out && params.require_leave_one_out && views.size() < 3) {
    return refuse("only " + std::to_string(views.size()) +
                  " arm pose(s): the leave-one-pose-out spread needs at least 3, and without it "
                  "the result cannot be judged");
  }
  if (params.leave_one_out && views.size() >= 3) {
    result.have_leave_one_out = true;
    for (std::size_t k = 0; k < views.size(); ++k) {
      const Registered loo = register_clouds(concat(round.sensor, k), concat(round.reference, k),
                                             radius, params, last.transform);
      const AxisValues d = axis_values(estimate.inverse() * (before_last * loo.transform));
      for (std::size_t a = 0; a < 6; ++a) {
        result.loo_spread[a] = std::max(result.loo_spread[a], std::abs(d[a]));
      }
    }
    say("leave-one-pose-out: " + std::to_string(views.size()) + " registrations, " +
        seconds_text(cpu_seconds() - started));
    const double t = std::max({result.loo_spread[0], result.loo_spread[1], result.loo_spread[2]});
    const double w = std::max({result.loo_spread[3], result.loo_spread[4], result.loo_spread[5]});
    if (t > params.max_loo_translation_m || w > params.max_loo_rotation_deg * M_PI / 180.0) {
      return refuse("leave-one-pose-out spread " + mm(t) + ", " + deg(w) + " above the bound " +
                    mm(params.max_loo_translation_m) + ", " +
                    deg(params.max_loo_rotation_deg * M_PI / 180.0) +
                    " (one pose pulls the result: check it, or add poses)");
    }
  }
  result.accepted = true;
  result.reason.clear();
  result.seconds = cpu_seconds() - started;
  return result;
}

}  // namespace safetrack::calibration
