// Kinect depth (drivers/depth/kinect_camera): the raw <-> mm conversion, and a replay through
// Debian's fakenect of a recording written here from simulated demo frames, into the self-filter,
// and into KinectDriver::acquire() with a joint input (self-filter at the input's pose, close
// range).
// ctest runs this binary with LD_LIBRARY_PATH=<fakenect> and FAKENECT_LOOP=0 (tests/depth/
// CMakeLists.txt); run directly against the real libfreenect without a Kinect, the replay test is
// skipped.
#include "safetrack/depth/kinect_camera.hpp"

#include <gtest/gtest.h>

#include <time.h>
#include <unistd.h>
#include <cmath>
#include <cstdlib>
#include <filesystem>

#include "demo_scene.hpp"
#include "kinect_driver_scene.hpp"
#include "safetrack/depth/self_filter.hpp"

namespace safetrack::depth {
namespace {

TEST(KinectConversionTest, RawToMillimetres) {
  EXPECT_EQ(kinect_raw_to_mm(kKinectRawNoValue), 0);
  EXPECT_EQ(kinect_raw_to_mm(4095), 0);
  // raw 0: 1 / 3.3309495161 = 0.3002 m.
  EXPECT_EQ(kinect_raw_to_mm(0), 300);
  // raw 800: 1 / (3.3309495161 - 2.45688128) = 1.1441 m.
  EXPECT_EQ(kinect_raw_to_mm(800), 1144);
  // Depth grows monotonically with raw up to 20 m (raw 1068; the model's pole is at 1084).
  for (std::uint16_t r = 1; r < 1060; ++r) ASSERT_GE(kinect_raw_to_mm(r), kinect_raw_to_mm(r - 1));
  EXPECT_EQ(kinect_raw_to_mm(1090), 0);
}

TEST(KinectConversionTest, RoundTripIsWithinHalfADisparityStep) {
  // Exact where a disparity step exceeds 1 mm (z > 0.57 m, raw > 513); nearer, several raw
  // values share a millimetre.
  for (std::uint16_t r = 520; r < 1060; ++r) {
    ASSERT_EQ(kinect_mm_to_raw(kinect_raw_to_mm(r)), r) << r;
  }
  EXPECT_EQ(kinect_mm_to_raw(0), kKinectRawNoValue);
  for (std::uint16_t mm = 500; mm < 8000; mm += 7) {
    const double z = mm * 1e-3;
    const double step_mm = 1000.0 * 0.0030711016 * z * z;  // dz/draw = -a z^2
    ASSERT_LE(std::abs(kinect_raw_to_mm(kinect_mm_to_raw(mm)) - mm), 0.5 * step_mm + 1.0) << mm;
  }
}

TEST(KinectFakenectTest, ReplayedFramesReachTheSelfFilter) {
  const demo::DemoScene a = demo::make_demo_scene(0.0015, 7);
  const demo::DemoScene b = demo::make_demo_scene(0.0015, 8);
  // Frames: a, a again (a hung camera repeats itself), b.
  const std::vector<std::vector<std::uint16_t>> frames{a.depth, a.depth, b.depth};
  const auto dir =
      std::filesystem::temp_directory_path() / ("safetrack_fakenect_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  ASSERT_TRUE(write_fakenect_recording(dir.string(), frames, 0.01, 5000, 1000).has_value());
  EXPECT_EQ(std::filesystem::file_size(dir / "d-1000.000000-5000.pgm"), 614417U);
  ::setenv("FAKENECT_PATH", dir.string().c_str(), 1);  // fakenect exits without it
  auto cam = KinectCamera::open(0);
  if (!cam) {
    std::filesystem::remove_all(dir);
    GTEST_SKIP() << "no Kinect and not under fakenect (" << cam.error() << ")";
  }
  SelfFilter filter(a.model, a.intrinsics, SelfFilterParams{});
  std::vector<std::uint16_t> depth(a.depth.size());
  std::vector<PixelClass> cls(depth.size());
  std::vector<std::uint32_t> stamps;
  std::vector<FrameStatus> statuses;
  int errors = 0;
  for (int i = 0; i < 10 && errors == 0; ++i) {
    std::uint32_t ts = 0;
    switch ((*cam)->poll(100, depth, ts)) {
      case KinectCamera::Poll::kFrame: {
        stamps.push_back(ts);
        const auto r = filter.process(depth, 640, 480, a.base_T_camera, a.link_poses, cls);
        statuses.push_back(r.status);
        if (stamps.size() == 1) {
          // Disparity quantisation (about 3 mm per step at 1 m) stays well inside the padding.
          const FilterScore sc = score_filter(a.truth, cls);
          EXPECT_GT(sc.robot_pixels, 20000U);
          EXPECT_LT(sc.robot_left_fraction(), 0.005);
          EXPECT_LT(sc.obstacle_removed_fraction(), 0.005);
          for (std::size_t k = 0; k < depth.size(); k += 997) {
            ASSERT_EQ(depth[k], kinect_raw_to_mm(kinect_mm_to_raw(a.depth[k]))) << k;
          }
        }
        break;
      }
      case KinectCamera::Poll::kNoFrame:
        break;
      case KinectCamera::Poll::kError:
        ++errors;  // FAKENECT_LOOP=0: the end of the recording
        break;
    }
  }
  std::filesystem::remove_all(dir);
  EXPECT_EQ(stamps, (std::vector<std::uint32_t>{5000, 6000, 7000}));
  EXPECT_EQ(statuses,
            (std::vector<FrameStatus>{FrameStatus::kOk, FrameStatus::kStuck, FrameStatus::kOk}));
  EXPECT_EQ(filter.counters().stuck, 1U);
  EXPECT_EQ((*cam)->counters().frames, 3U);
  EXPECT_EQ(errors, 1);
}

// Selection by serial goes through freenect_open_device_by_camera_serial; Debian's fakenect
// accepts any serial for its one replayed device, so this shows the call path and the frames,
// not the choice between two cameras (that needs two real Kinects). An index beyond the device
// count is an error that names the index.
TEST(KinectFakenectTest, OpensBySerialAndRefusesAMissingIndex) {
  const demo::DemoScene a = demo::make_demo_scene(0.0015, 7);
  const auto dir = std::filesystem::temp_directory_path() /
                   ("safetrack_fakenect_serial_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  const std::vector<std::vector<std::uint16_t>> frames{a.depth};
  ASSERT_TRUE(write_fakenect_recording(dir.string(), frames, 0.01, 5000, 1000).has_value());
  ::setenv("FAKENECT_PATH", dir.string().c_str(), 1);
  auto by_serial = KinectCamera::open_by_serial("A00365A10630110A");
  if (!by_serial) {
    std::filesystem::remove_all(dir);
    GTEST_SKIP() << "no Kinect and not under fakenect (" << by_serial.error() << ")";
  }
  std::vector<std::uint16_t> depth(a.depth.size());
  std::uint32_t ts = 0;
  KinectCamera::Poll poll = KinectCamera::Poll::kNoFrame;
  for (int i = 0; i < 10 && poll == KinectCamera::Poll::kNoFrame; ++i) {
    poll = (*by_serial)->poll(100, depth, ts);
  }
  EXPECT_EQ(poll, KinectCamera::Poll::kFrame);
  EXPECT_EQ(ts, 5000U);
  by_serial->reset();
  auto missing = KinectCamera::open(3);
  std::filesystem::remove_all(dir);
  ASSERT_FALSE(missing.has_value());
  EXPECT_NE(missing.error().find("Kinect 3"), std::string::npos) << missing.error();
}

TEST(KinectFakenectTest, DriverFollowsTheJointInputOnReplayedFrames) {
  namespace k = drivers::kinect;
  const k::KinectParams params = k::scene::scene_params();  // replay_path "": libfreenect here
  auto created = k::KinectDriver::create(params, k::scene::front_mount(),
                                         std::filesystem::path(SAFETRACK_DEMO_URDF), 15);
  ASSERT_TRUE(created.has_value()) << created.error();
  k::KinectDriver& driver = **created;
  const std::vector<double> q = k::scene::leaning_arm(driver.model());
  drivers::JointPositionsInput input;
  k::scene::publish(input, k::scene::to_joint_positions(q, 1));
  driver.set_joint_input(&input);
  const std::vector<SimObstacle> person{k::scene::standing_cylinder(1.2, 0.5)};
  const std::vector<std::vector<std::uint16_t>> frames{
      k::scene::render(driver, q, person, 0.0015, 11),
      k::scene::render(driver, q, person, 0.0015, 12)};
  const auto dir = std::filesystem::temp_directory_path() /
                   ("safetrack_fakenect_driver_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  ASSERT_TRUE(write_fakenect_recording(dir.string(), frames, 0.01, 5000, 1000).has_value());
  ::setenv("FAKENECT_PATH", dir.string().c_str(), 1);  // fakenect exits without it

  std::vector<ObstaclePoint> out(2000);
  drivers::AcquireResult batch;
  for (int i = 0; i < 50 && batch.status != drivers::AcquireResult::Status::kBatch; ++i) {
    timespec ts{};
    clock_gettime(CLOCK_MONOTONIC, &ts);
    batch = driver.acquire(static_cast<MonoTimeNs>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec, out);
    if (driver.kinect_counters().open_failures > 0) break;
  }
  std::filesystem::remove_all(dir);
  if (driver.kinect_counters().open_failures > 0) {
    GTEST_SKIP() << "no Kinect and not under fakenect (" << driver.last_error() << ")";
  }
  ASSERT_EQ(batch.status, drivers::AcquireResult::Status::kBatch);
  EXPECT_EQ(driver.kinect_counters().joint_updates, 1U);
  ASSERT_TRUE(std::isfinite(batch.close_range_min_distance_m));

  // The same frame as fakenect delivers it (through the 11-bit raw values), given to a second
  // driver's process_frame(): the same points and the same distance.
  std::vector<std::uint16_t> replayed(frames[0].size());
  for (std::size_t i = 0; i < replayed.size(); ++i) {
    replayed[i] = kinect_raw_to_mm(kinect_mm_to_raw(frames[0][i]));
  }
  auto reference = k::KinectDriver::create(params, k::scene::front_mount(),
                                           std::filesystem::path(SAFETRACK_DEMO_URDF), 15);
  ASSERT_TRUE(reference.has_value());
  drivers::JointPositionsInput reference_input;
  k::scene::publish(reference_input, k::scene::to_joint_positions(q, 1));
  (*reference)->set_joint_input(&reference_input);
  std::vector<ObstaclePoint> reference_out(2000);
  const drivers::AcquireResult expected = (*reference)->process_frame(0, replayed, reference_out);
  ASSERT_EQ(expected.status, drivers::AcquireResult::Status::kBatch);
  EXPECT_EQ(batch.point_count, expected.point_count);
  EXPECT_EQ(batch.close_range_min_distance_m, expected.close_range_min_distance_m);
  EXPECT_EQ(driver.last_close_range().link, (*reference)->last_close_range().link);
}

}  // namespace
}  // namespace safetrack::depth
