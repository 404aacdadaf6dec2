// Fuzz target of the depth-frame checks and reduction (drivers/depth SelfFilter, the Kinect
// driver's per-frame work): a fuzzed depth frame (optionally as raw 11-bit Kinect disparity,
// converted with kinect_raw_to_mm as KinectCamera::poll does), a fuzzed camera pose, fuzzed
// joint positions of the shipped robot model (forward kinematics, as the driver's joint update)
// and fuzzed filter parameters within their config bounds, on a small image (1..64 x 1..48
// pixels, the intrinsics scaled to it) so that many frames run per second. The 640 x 480 driver
// path around it (KinectDriver::process_frame: cells -> points, close range on a PCL octree) is
// not fuzzed here.
//
// Properties: every pixel is counted in exactly one class; the invalid pixels are the zero
// readings; all-invalid is reported exactly when every pixel is zero; the same frame again is
// stuck; a frame of another size and a wrong link-pose span are refused; every kept pixel lands
// in one reduction cell and one point, inside the grid and the height band.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <numeric>
#include <vector>

#include <Eigen/Geometry>

#include "fuzz_check.hpp"
#include "fuzz_reader.hpp"
#include "fuzz_robot.hpp"
#include "safetrack/depth/kinect_camera.hpp"
#include "safetrack/depth/self_filter.hpp"

namespace {

namespace depth = safetrack::depth;
namespace robot = safetrack::robot;
using safetrack::fuzz::Reader;

const robot::RobotModel& model() {
  return safetrack::fuzz::shipped_robot();
}

// A value in [lo, hi] from one byte.
double in_range(Reader& in, double lo, double hi) {
  return lo + (hi - lo) * in.byte() / 255.0;
}

depth::SelfFilterParams params(Reader& in) {
  depth::SelfFilterParams p;  // within the config bounds (SelfFilterParams::serialize)
  p.padding_m = in_range(in, 0.0, 0.5);
  p.min_depth_m = in_range(in, 0.05, 10.0);
  p.max_depth_m = in_range(in, 0.1, 20.0);
  p.floor_height_m = in_range(in, -1.0, 1.0);
  p.ceiling_height_m = in_range(in, 0.1, 10.0);
  // At most 256 x 256 cells here (the default is 160 x 160): filling a larger grid's cell table
  // per input would take most of the time (the config bounds allow 20000 x 20000, see the report).
  p.grid_resolution_m = in_range(in, 0.01, 1.0);
  p.grid_size_m = std::min(in_range(in, 1.0, 200.0), 256.0 * p.grid_resolution_m);
  return p;
}

Eigen::Isometry3d camera_pose(Reader& in) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.translate(Eigen::Vector3d(in_range(in, -2, 2), in_range(in, -2, 2), in_range(in, -0.5, 3)));
  t.rotate(Eigen::AngleAxisd(in_range(in, -M_PI, M_PI), Eigen::Vector3d::UnitZ()) *
           Eigen::AngleAxisd(in_range(in, -M_PI, M_PI), Eigen::Vector3d::UnitY()) *
           Eigen::AngleAxisd(in_range(in, -M_PI, M_PI), Eigen::Vector3d::UnitX()));
  return t;
}

std::vector<Eigen::Isometry3d> link_poses(Reader& in) {
  std::vector<double> q = model().zero_positions();
  for (std::size_t j = 0; j < q.size(); ++j) {
    const robot::Joint& joint = model().joints()[j];
    const bool limited =
        joint.type == robot::JointType::kRevolute || joint.type == robot::JointType::kPrismatic;
    q[j] =
        limited ? in_range(in, joint.limits.lower, joint.limits.upper) : in_range(in, -M_PI, M_PI);
  }
  std::vector<Eigen::Isometry3d> poses(model().link_count());
  SAFETRACK_FUZZ_CHECK(model().forward_kinematics(q, poses));
  return poses;
}

void check_result(const depth::SelfFilterResult& r, const depth::SelfFilter& filter,
                  const std::vector<std::uint16_t>& frame,
                  const std::vector<depth::PixelClass>& labels) {
  const std::uint64_t total = std::accumulate(r.pixels.begin(), r.pixels.end(), std::uint64_t{0});
  SAFETRACK_FUZZ_CHECK(total == frame.size());
  const auto zeros = static_cast<std::uint32_t>(std::count(frame.begin(), frame.end(), 0));
  SAFETRACK_FUZZ_CHECK(r.count(depth::PixelClass::kInvalid) == zeros);
  SAFETRACK_FUZZ_CHECK((r.status == depth::FrameStatus::kAllInvalid) == (zeros == frame.size()));
  for (std::size_t i = 0; i < frame.size(); ++i) {
    SAFETRACK_FUZZ_CHECK((labels[i] == depth::PixelClass::kInvalid) == (frame[i] == 0));
  }
  const depth::SelfFilterParams& p = filter.params();
  const int cells_per_side =
      std::max(1, static_cast<int>(std::lround(p.grid_size_m / p.grid_resolution_m)));
  std::uint64_t in_cells = 0;
  for (const depth::DepthCell& c : r.cells) {
    SAFETRACK_FUZZ_CHECK(c.ix >= 0 && c.iy >= 0 && c.ix < cells_per_side && c.iy < cells_per_side);
    SAFETRACK_FUZZ_CHECK(c.count > 0 && c.min_z_m <= c.max_z_m);
    SAFETRACK_FUZZ_CHECK(c.min_z_m > static_cast<float>(p.floor_height_m));
    SAFETRACK_FUZZ_CHECK(c.max_z_m < static_cast<float>(p.ceiling_height_m));
    in_cells += c.count;
  }
  const std::uint32_t kept = r.count(depth::PixelClass::kKept);
  SAFETRACK_FUZZ_CHECK(in_cells == kept);
  SAFETRACK_FUZZ_CHECK(r.points.size() == kept);
  for (const safetrack::ObstaclePoint& pt : r.points) {
    SAFETRACK_FUZZ_CHECK(std::isfinite(pt.x_m) && std::isfinite(pt.y_m) && std::isfinite(pt.z_m));
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  Reader in(data, size);
  const std::uint8_t mode = in.byte();
  depth::CameraIntrinsics k;
  k.width = 1 + in.byte() % 64;
  k.height = 1 + in.byte() % 48;
  const double scale = k.width / 640.0;  // the Kinect's field of view on fewer pixels
  k.fx *= scale;
  k.fy *= scale;
  k.cx = k.cx * scale + in_range(in, -2, 2);
  k.cy = k.cy * scale + in_range(in, -2, 2);
  depth::SelfFilter filter(model(), k, params(in), true);
  const Eigen::Isometry3d base_T_camera = camera_pose(in);
  const std::vector<Eigen::Isometry3d> poses = link_poses(in);

  const auto n = static_cast<std::size_t>(k.width) * static_cast<std::size_t>(k.height);
  std::vector<std::uint16_t> frame(n);
  for (std::uint16_t& px : frame) {
    const auto v = in.value<std::uint16_t>();
    // Raw Kinect frames carry 11 bits; poll() masks and converts them through its table.
    px = (mode & 1U) != 0 ? depth::kinect_raw_to_mm(v & 0x7FFU) : v;
  }
  std::vector<depth::PixelClass> labels(n);
  const depth::SelfFilterResult r =
      filter.process(frame, k.width, k.height, base_T_camera, poses, labels);
  SAFETRACK_FUZZ_CHECK(r.status == depth::FrameStatus::kOk ||
                       r.status == depth::FrameStatus::kAllInvalid);
  check_result(r, filter, frame, labels);

  // A hung camera repeats its frame; a broken stream delivers another size.
  SAFETRACK_FUZZ_CHECK(filter.process(frame, k.width, k.height, base_T_camera, poses).status ==
                       depth::FrameStatus::kStuck);
  SAFETRACK_FUZZ_CHECK(filter.process(frame, k.width + 1, k.height, base_T_camera, poses).status ==
                       depth::FrameStatus::kWrongSize);
  if (!poses.empty()) {
    const std::span<const Eigen::Isometry3d> fewer(poses.data(), poses.size() - 1);
    SAFETRACK_FUZZ_CHECK(filter.process(frame, k.width, k.height, base_T_camera, fewer).status ==
                         depth::FrameStatus::kBadLinkPoses);
  }
  return 0;
}
