// Depth preprocessing on one 640 x 480 frame of the demo robot (tests/depth/demo_scene.hpp: the
// rear-left camera panned forward-left, the arm reaching into about 10 % of the view, a person and
// a box, Kinect-like noise):
//   BM_SelfFilter/<padding mm>   SelfFilter::process: bad-frame hash, self-filter, height band,
//                                grid-cell reduction and kept points. Goal < 5 ms on one core.
//                                With the calibration check's counts (misfit_px: default band).
//   BM_SelfFilterNoBand/40       the same without the check's residual band (its fit test stays).
//   BM_ForwardKinematics         forward kinematics of the demo robot (22 links).
//   BM_LinkDistance/<mode>       octree build (set_points) + min distance of the 7 arm links
//                                (compute) on the frame's self-filtered points.
//                                mode 0: default height band (floor removed), max distance 1.5 m;
//                                mode 1: the full frame: floor kept and max distance 10 m, so every
//                                valid pixel's point goes into the octree.
//   BM_KinectDriverFrame         KinectDriver::process_frame (what acquire() does per frame) on
//                                tests/depth/kinect_driver_scene.hpp (camera in front of the
//                                robot, arm leaning towards it, a person 0.34 m from the arm), a
//                                joint update every frame, default keys: self_ms = forward
//                                kinematics + self-filter (keeping points) + reduction,
//                                close_ms = octree build + distances of the 11 default links.
// Times are the thread's CPU time (CLOCK_THREAD_CPUTIME_ID, manual time) so that other load on a
// shared machine inflates them less; wall_ms is the wall-clock time of the same work.
//
// Run (Release or RelWithDebInfo, not sanitized):
//   bench_depth --benchmark_repetitions=3
#include <benchmark/benchmark.h>

#include <chrono>
#include <ctime>
#include <vector>

#include "demo_scene.hpp"
#include "kinect_driver_scene.hpp"
#include "safetrack/depth/link_distance.hpp"
#include "safetrack/depth/self_filter.hpp"

namespace {

using namespace safetrack;
using namespace safetrack::depth;

double thread_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

const demo::DemoScene& scene() {
  static const demo::DemoScene s = demo::make_demo_scene(0.0015);
  return s;
}

/// `band_m`: the calibration check's residual band (the default 0.04 m, or 0: its band off).
void self_filter(benchmark::State& state, double band_m) {
  const auto& s = scene();
  SelfFilterParams p;
  p.padding_m = static_cast<double>(state.range(0)) * 1e-3;
  p.residual_band_m = band_m;
  SelfFilter f(s.model, s.intrinsics, p);
  std::vector<std::uint16_t> depth = s.depth;
  SelfFilterResult r;
  double wall = 0.0;
  for (auto _ : state) {
    depth[0] ^= 1U;  // a new frame each time, or the stuck-frame check would reject it
    const auto w0 = std::chrono::steady_clock::now();
    const double t0 = thread_seconds();
    r = f.process(depth, 640, 480, s.base_T_camera, s.link_poses);
    const double t1 = thread_seconds();
    wall += std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
    benchmark::DoNotOptimize(r);
    state.SetIterationTime(t1 - t0);
  }
  state.counters["tested_px"] = static_cast<double>(f.pixels_tested());
  state.counters["robot_px"] = r.count(PixelClass::kRobot);
  state.counters["misfit_px"] = r.robot_misfit();
  state.counters["kept_px"] = r.count(PixelClass::kKept);
  state.counters["cells"] = static_cast<double>(r.cells.size());
  state.counters["wall_ms"] =
      benchmark::Counter(1e3 * wall / static_cast<double>(state.iterations()));
}
void BM_SelfFilter(benchmark::State& state) {
  self_filter(state, SelfFilterParams{}.residual_band_m);
}
BENCHMARK(BM_SelfFilter)->Arg(40)->Arg(0)->UseManualTime()->Unit(benchmark::kMillisecond);
void BM_SelfFilterNoBand(benchmark::State& state) {
  self_filter(state, 0.0);
}
BENCHMARK(BM_SelfFilterNoBand)->Arg(40)->UseManualTime()->Unit(benchmark::kMillisecond);

void BM_ForwardKinematics(benchmark::State& state) {
  const auto& s = scene();
  std::vector<Eigen::Isometry3d> poses(s.model.link_count());
  for (auto _ : state) {
    s.model.forward_kinematics(s.q, poses);
    benchmark::DoNotOptimize(poses.data());
  }
}
BENCHMARK(BM_ForwardKinematics)->Unit(benchmark::kMicrosecond);

void BM_LinkDistance(benchmark::State& state) {
  const auto& s = scene();
  const bool full = state.range(0) == 1;
  SelfFilterParams fp;
  if (full) fp.floor_height_m = -1.0;
  SelfFilter f(s.model, s.intrinsics, fp);
  const auto r = f.process(s.depth, 640, 480, s.base_T_camera, s.link_poses);
  const std::vector<ObstaclePoint> points(r.points.begin(), r.points.end());
  LinkDistanceParams lp;
  if (full) lp.max_distance_m = 10.0;
  const std::vector<std::string> links{"arm_link1", "arm_link2", "arm_link3",          "arm_link4",
                                       "arm_link5", "arm_link6", "gripper_finger_link"};
  auto mon = LinkDistanceMonitor::create(s.model, links, lp);
  if (!mon) {
    state.SkipWithError(mon.error().c_str());
    return;
  }
  std::vector<LinkDistance> out(mon->link_count());
  double build = 0.0;
  double query = 0.0;
  double wall = 0.0;
  for (auto _ : state) {
    const auto w0 = std::chrono::steady_clock::now();
    const double t0 = thread_seconds();
    mon->set_points(points, s.link_poses);
    const double t1 = thread_seconds();
    mon->compute(s.link_poses, out);
    const double t2 = thread_seconds();
    wall += std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
    benchmark::DoNotOptimize(out.data());
    build += t1 - t0;
    query += t2 - t1;
    state.SetIterationTime(t2 - t0);
  }
  const auto n = static_cast<double>(state.iterations());
  double min_d = 1e9;
  for (const auto& d : out) min_d = std::min(min_d, d.distance_m);
  state.counters["points_in"] = static_cast<double>(points.size());
  state.counters["octree_pts"] = static_cast<double>(mon->points_in_octree());
  state.counters["build_ms"] = 1e3 * build / n;
  state.counters["query_ms"] = 1e3 * query / n;
  state.counters["wall_ms"] = 1e3 * wall / n;
  state.counters["min_dist_m"] = min_d;
}
BENCHMARK(BM_LinkDistance)->Arg(0)->Arg(1)->UseManualTime()->Unit(benchmark::kMillisecond);

void BM_KinectDriverFrame(benchmark::State& state) {
  using namespace safetrack::drivers;
  using namespace safetrack::drivers::kinect;
  auto created = KinectDriver::create(scene::scene_params(), scene::front_mount(),
                                      demo::load_demo_model(), 15);
  if (!created) {
    state.SkipWithError(created.error().c_str());
    return;
  }
  KinectDriver& driver = **created;
  const std::vector<double> q = scene::leaning_arm(driver.model());
  JointPositionsInput input;
  driver.set_joint_input(&input);
  const std::vector<SimObstacle> person{scene::standing_cylinder(1.2, 0.5)};
  std::vector<std::uint16_t> depth = scene::render(driver, q, person, 0.0015, 3);
  std::vector<ObstaclePoint> out(2000);
  double self = 0.0;
  double close = 0.0;
  AcquireResult r;
  for (auto _ : state) {
    depth[0] ^= 1U;  // a new frame each time
    scene::publish(input, scene::to_joint_positions(q, 1));
    const double t0 = thread_seconds();
    r = driver.process_frame(1, depth, out);
    state.SetIterationTime(thread_seconds() - t0);
    self += 1e-9 * static_cast<double>(driver.kinect_counters().last_cost_ns);
    close += 1e-9 * static_cast<double>(driver.kinect_counters().last_close_range_cost_ns);
  }
  const auto n = static_cast<double>(state.iterations());
  state.counters["self_ms"] = 1e3 * self / n;
  state.counters["close_ms"] = 1e3 * close / n;
  state.counters["kept_px"] = static_cast<double>(driver.kinect_counters().last_kept_pixels);
  state.counters["points"] = r.point_count;
  state.counters["min_dist_m"] = r.close_range_min_distance_m;
}
BENCHMARK(BM_KinectDriverFrame)->UseManualTime()->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
