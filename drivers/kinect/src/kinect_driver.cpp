#include "safetrack/drivers/kinect/kinect_driver.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <limits>
#include <optional>
#include <string_view>
#include <utility>

#include "safetrack/robot_model/urdf_loader.hpp"

extern char** environ;

namespace safetrack::drivers::kinect {
namespace {

constexpr std::size_t kPixels =
    static_cast<std::size_t>(depth::kKinectWidth) * depth::kKinectHeight;
constexpr std::size_t kPumpFrameBytes = sizeof(PumpFrameHeader) + kPixels * sizeof(std::uint16_t);

MonoTimeNs mono_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<MonoTimeNs>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

/// "a, b,c" -> {"a", "b", "c"}; blanks around names and empty items are dropped.
std::vector<std::string> split_link_list(std::string_view text) {
  std::vector<std::string> names;
  while (!text.empty()) {
    const std::size_t comma = text.find(',');
    std::string_view item = text.substr(0, comma);
    text = comma == std::string_view::npos ? std::string_view{} : text.substr(comma + 1);
    const std::size_t first = item.find_first_not_of(" \t");
    if (first == std::string_view::npos) continue;
    item = item.substr(first, item.find_last_not_of(" \t") - first + 1);
    names.emplace_back(item);
  }
  return names;
}

/// Links with collision geometry that some movable joint between them and the root moves: the
/// arm (and pan/tilt mounts), not the base and what is fixed to it.
std::vector<std::string> moved_links_with_geometry(const robot::RobotModel& model) {
  const std::vector<bool> moved = model.links_moved_by_joints();
  std::vector<std::string> names;
  for (std::size_t l = 0; l < model.link_count(); ++l) {
    if (moved[l] && !model.links()[l].collisions.empty()) names.push_back(model.links()[l].name);
  }
  return names;
}

}  // namespace

Eigen::Isometry3d base_T_optical(const SensorMount& mount, double pitch_rad) {
  // Optical axes in the camera body frame (x forward, y left, z up): x_opt = -y, y_opt = -z,
  // z_opt = x.
  Eigen::Matrix3d body_R_optical;
  body_R_optical << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.translate(Eigen::Vector3d(mount.x_m, mount.y_m, mount.z_m));
  t.rotate(Eigen::AngleAxisd(mount.yaw_rad, Eigen::Vector3d::UnitZ()));
  t.rotate(Eigen::AngleAxisd(pitch_rad, Eigen::Vector3d::UnitY()));  // +pitch: x tips down
  t.rotate(body_R_optical);
  return t;
}

Expected<std::unique_ptr<KinectDriver>, std::string> KinectDriver::create(
    const KinectParams& params, const SensorMount& mount, const std::filesystem::path& urdf,
    double rate_hz) {
  if (urdf.empty()) {
    // No robot model: nothing is self-filtered (the robot's own parts become obstacles) and
    // there are no links to measure distances from.
    auto bare = robot::RobotModel::create("no_urdf", {robot::Link{"base_link", {}}}, {});
    if (!bare) return Unexpected{"empty robot model: " + bare.error()};
    KinectParams without_model = params;
    without_model.close_range.enabled = false;
    return create(without_model, mount, std::move(*bare), rate_hz);
  }
  auto model = robot::load_urdf_file(urdf.string());
  if (!model) return Unexpected{"urdf: " + model.error()};
  return create(params, mount, std::move(*model), rate_hz);
}

Expected<std::unique_ptr<KinectDriver>, std::string> KinectDriver::create(
    const KinectParams& params, const SensorMount& mount, robot::RobotModel model, double rate_hz) {
  std::vector<std::string> links;
  std::optional<depth::LinkDistanceMonitor> monitor;
  if (params.close_range.enabled) {
    links = split_link_list(params.close_range.links);
    if (links.empty()) links = moved_links_with_geometry(model);
    if (!links.empty()) {
      auto created = depth::LinkDistanceMonitor::create(model, links, params.close_range);
      if (!created) return Unexpected{"close_range.links: " + created.error()};
      monitor.emplace(std::move(*created));
    }
  }
  return std::unique_ptr<KinectDriver>(new KinectDriver(params, mount, std::move(model), rate_hz,
                                                        std::move(links), std::move(monitor)));
}

KinectDriver::KinectDriver(const KinectParams& params, const SensorMount& mount,
                           robot::RobotModel model, double rate_hz,
                           std::vector<std::string> close_range_links,
                           std::optional<depth::LinkDistanceMonitor> close_range)
    : params_(params),
      base_T_camera_(base_T_optical(mount, params.pitch_deg * M_PI / 180.0)),
      model_(std::move(model)),
      close_range_links_(close_range ? std::move(close_range_links) : std::vector<std::string>{}),
      // The close range needs every kept point, not only the reduced cells.
      filter_(model_, params.camera_intrinsics(), params.filter,
              /*keep_points=*/close_range.has_value()),
      close_range_(std::move(close_range)) {
  if (close_range_) link_distances_.resize(close_range_->link_count());
  link_poses_.resize(model_.link_count());
  const std::vector<double> home = model_.zero_positions();
  model_.forward_kinematics(home, link_poses_);
  depth_mm_.assign(kPixels, 0);
  if (!params_.replay_path.empty()) pump_buf_.resize(kPumpFrameBytes);
  // Half a period at most, so acquire() returns within its period.
  poll_timeout_ms_ = std::clamp(static_cast<int>(500.0 / rate_hz), 1, 50);
}

KinectDriver::~KinectDriver() {
  close(0, {});
}

bool KinectDriver::is_open() const {
  return camera_ != nullptr || pump_fd_ >= 0;
}

bool KinectDriver::open(MonoTimeNs now_ns) {
  if (params_.replay_path.empty()) {
    auto cam = params_.serial.empty() ? depth::KinectCamera::open(params_.index)
                                      : depth::KinectCamera::open_by_serial(params_.serial);
    if (!cam) {
      last_error_ = cam.error();
    } else {
      camera_ = std::move(*cam);
    }
  } else {
    int fds[2];
    if (pipe2(fds, O_CLOEXEC) != 0) {
      last_error_ = std::string("pipe: ") + std::strerror(errno);
    } else {
      fcntl(fds[0], F_SETPIPE_SZ, 1 << 20);  // best effort: a whole frame in flight
      fcntl(fds[0], F_SETFL, O_NONBLOCK);
      std::vector<std::string> env_text{"FAKENECT_PATH=" + params_.replay_path,
                                        "LD_LIBRARY_PATH=" + params_.fakenect_library_dir};
      std::vector<char*> envp;
      for (char** e = environ; *e != nullptr; ++e) {
        if (std::strncmp(*e, "FAKENECT_PATH=", 14) != 0 &&
            std::strncmp(*e, "LD_LIBRARY_PATH=", 16) != 0) {
          envp.push_back(*e);
        }
      }
      for (auto& s : env_text) envp.push_back(s.data());
      envp.push_back(nullptr);
      std::string index = std::to_string(params_.index);
      std::string prog = params_.pump;
      std::string loop = "--loop";
      std::vector<char*> argv{prog.data(), index.data(), nullptr, nullptr};
      if (params_.replay_loop) argv[2] = loop.data();
      posix_spawn_file_actions_t fa;
      posix_spawn_file_actions_init(&fa);
      posix_spawn_file_actions_adddup2(&fa, fds[1], STDOUT_FILENO);
      posix_spawnattr_t attr;
      posix_spawnattr_init(&attr);
      // The daemon's threads block SIGTERM/SIGINT; the pump must not inherit that.
      sigset_t none;
      sigemptyset(&none);
      sigset_t defaults;
      sigemptyset(&defaults);
      sigaddset(&defaults, SIGPIPE);
      sigaddset(&defaults, SIGTERM);
      sigaddset(&defaults, SIGINT);
      posix_spawnattr_setsigmask(&attr, &none);
      posix_spawnattr_setsigdefault(&attr, &defaults);
      posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETSIGMASK | POSIX_SPAWN_SETSIGDEF);
      pid_t pid = -1;
      const int rc = posix_spawnp(&pid, prog.c_str(), &fa, &attr, argv.data(), envp.data());
      posix_spawn_file_actions_destroy(&fa);
      posix_spawnattr_destroy(&attr);
      ::close(fds[1]);
      if (rc != 0) {
        ::close(fds[0]);
        last_error_ = "cannot start pump '" + prog + "': " + std::strerror(rc);
      } else {
        pump_pid_ = pid;
        pump_fd_ = fds[0];
        pump_fill_ = 0;
      }
    }
  }
  if (!is_open()) {
    ++kc_.open_failures;
    backoff_s_ =
        backoff_s_ <= 0.0 ? params_.reopen_min_s : std::min(2.0 * backoff_s_, params_.reopen_max_s);
    next_open_ns_ = now_ns + static_cast<MonoTimeNs>(backoff_s_ * 1e9);
    return false;
  }
  if (was_open_) ++counters_.reconnects;
  was_open_ = true;
  backoff_s_ = 0.0;
  return true;
}

void KinectDriver::close(MonoTimeNs now_ns, std::string why) {
  if (!is_open()) return;
  camera_.reset();
  if (pump_fd_ >= 0) {
    ::close(pump_fd_);
    pump_fd_ = -1;
  }
  if (pump_pid_ > 0) {
    ::kill(pump_pid_, SIGTERM);
    int status = 0;
    while (waitpid(pump_pid_, &status, 0) < 0 && errno == EINTR) {
    }
    pump_pid_ = -1;
  }
  if (!why.empty()) {
    ++kc_.lost;
    last_error_ = std::move(why);
  }
  backoff_s_ = params_.reopen_min_s;
  next_open_ns_ = now_ns + static_cast<MonoTimeNs>(backoff_s_ * 1e9);
}

depth::KinectCamera::Poll KinectDriver::poll_pump(int timeout_ms) {
  using P = depth::KinectCamera::Poll;
  pollfd pfd{pump_fd_, POLLIN, 0};
  const int ready = ::poll(&pfd, 1, timeout_ms);
  if (ready < 0) return errno == EINTR ? P::kNoFrame : P::kError;
  if (ready == 0) return P::kNoFrame;
  while (pump_fill_ < pump_buf_.size()) {
    const ssize_t n =
        ::read(pump_fd_, pump_buf_.data() + pump_fill_, pump_buf_.size() - pump_fill_);
    if (n > 0) {
      pump_fill_ += static_cast<std::size_t>(n);
      continue;
    }
    if (n == 0) return P::kError;  // the pump exited
    if (errno == EINTR) continue;
    if (errno == EAGAIN || errno == EWOULDBLOCK) return P::kNoFrame;  // partial frame so far
    return P::kError;
  }
  pump_fill_ = 0;
  PumpFrameHeader h;
  std::memcpy(&h, pump_buf_.data(), sizeof(h));
  if (h.magic != PumpFrameHeader::kPumpMagic) {
    ++kc_.wrong_size;
    ++counters_.malformed;
    return P::kError;  // out of step: restart the pump
  }
  std::memcpy(depth_mm_.data(), pump_buf_.data() + sizeof(h), kPixels * sizeof(std::uint16_t));
  return P::kFrame;
}

depth::KinectCamera::Poll KinectDriver::poll_frame(int timeout_ms) {
  if (camera_) {
    std::uint32_t ts = 0;
    return camera_->poll(timeout_ms, depth_mm_, ts);
  }
  return poll_pump(timeout_ms);
}

AcquireResult KinectDriver::report(AcquireResult r, SensorFault f) {
  reported_ = f;
  return report(r);
}

AcquireResult KinectDriver::report(AcquireResult r) const {
  r.condition = condition_of(reported_);
  r.fault = reported_;
  return r;
}

AcquireResult KinectDriver::acquire(MonoTimeNs now_ns, std::span<ObstaclePoint> out) {
  AcquireResult r;
  if (!is_open()) {
    if (now_ns < next_open_ns_) return report(r);  // waiting to reopen: no data
    if (!open(now_ns)) {
      ++counters_.faults;
      r.status = AcquireResult::Status::kFault;
      return report(r, SensorFault::kConnectFailed);
    }
  }
  switch (poll_frame(poll_timeout_ms_)) {
    case depth::KinectCamera::Poll::kNoFrame:
      ++kc_.no_data;
      return report(r);
    case depth::KinectCamera::Poll::kError:
      close(now_ns,
            camera_ ? "libfreenect error (camera unplugged or replay ended)" : "pump stream ended");
      ++counters_.faults;
      r.status = AcquireResult::Status::kFault;
      return report(r, SensorFault::kConnectionLost);
    case depth::KinectCamera::Poll::kFrame:
      break;
  }
  return process_frame(mono_ns(), depth_mm_, out);
}

void KinectDriver::update_link_poses() {
  if (joint_input_ == nullptr || !joint_input_->take()) return;
  const JointPositions& joints = joint_input_->read();
  const std::size_t n = model_.joint_count();
  if (joints.count != n || n > kMaxJointPositions) {
    ++kc_.joint_updates_rejected;  // another robot model's joints: keep the last poses
    return;
  }
  const std::span<const double> positions(joints.by_joint_index.data(), n);
  if (!std::all_of(positions.begin(), positions.end(), [](double q) { return std::isfinite(q); }) ||
      !model_.forward_kinematics(positions, link_poses_)) {
    ++kc_.joint_updates_rejected;
    return;
  }
  ++kc_.joint_updates;
}

void KinectDriver::measure_close_range(MonoTimeNs stamp_ns, std::span<const ObstaclePoint> points) {
  KinectCloseRange result;
  result.stamp_ns = stamp_ns;
  close_range_->set_points(points, link_poses_);
  if (close_range_->compute(link_poses_, link_distances_)) {
    const auto nearest =
        std::min_element(link_distances_.begin(), link_distances_.end(),
                         [](const depth::LinkDistance& a, const depth::LinkDistance& b) {
                           return a.distance_m < b.distance_m;
                         });
    result.min_distance_m = std::numeric_limits<float>::infinity();
    if (nearest != link_distances_.end() && std::isfinite(nearest->distance_m)) {
      result.min_distance_m = static_cast<float>(nearest->distance_m);
      result.link = model_.links()[nearest->link].name;
      result.closest = nearest->closest;
    }
  }
  last_close_range_ = result;
}

AcquireResult KinectDriver::process_frame(MonoTimeNs stamp_ns,
                                          std::span<const std::uint16_t> depth_mm,
                                          std::span<ObstaclePoint> out) {
  ++kc_.frames;
  ++counters_.telegrams;  // a depth frame is the camera's telegram
  AcquireResult r;
  const MonoTimeNs t0 = mono_ns();
  update_link_poses();  // before the self-filter: it removes the robot where it is now
  const depth::SelfFilterResult fr = filter_.process(
      depth_mm, depth::kKinectWidth, depth::kKinectHeight, base_T_camera_, link_poses_);
  kc_.last_robot_pixels = fr.count(depth::PixelClass::kRobot);
  kc_.last_kept_pixels = fr.count(depth::PixelClass::kKept);
  kc_.last_robot_misfit_pixels = fr.robot_misfit();
  switch (fr.status) {
    case depth::FrameStatus::kOk:
      break;
    case depth::FrameStatus::kStuck:
      // A hung camera repeats its last frame: nothing new, which staleness and the health
      // message about stuck frames already say.
      ++kc_.stuck;
      ++counters_.malformed;
      return report(r);
    case depth::FrameStatus::kAllInvalid:  // covered or dazzled: nothing it sees is measured
      ++kc_.all_invalid;
      ++counters_.malformed;
      return report(r, SensorFault::kTooFewReturns);
    case depth::FrameStatus::kWrongSize:
      ++kc_.wrong_size;
      ++counters_.malformed;
      return report(r, SensorFault::kProtocolError);
    case depth::FrameStatus::kBadLinkPoses:  // the robot model cannot place the self-filter
      ++counters_.faults;
      r.status = AcquireResult::Status::kFault;
      return report(r, SensorFault::kConfigError);
  }
  const auto& fp = filter_.params();
  const double origin = -0.5 * fp.grid_size_m;
  const double res = fp.grid_resolution_m;
  const std::size_t cap = std::min(out.size(), params_.max_points_per_batch());
  const auto min_count = static_cast<std::uint32_t>(params_.min_points_per_cell);
  std::uint32_t n = 0;
  for (const depth::DepthCell& c : fr.cells) {
    if (c.count < min_count) continue;
    if (n >= cap) {
      ++kc_.cells_dropped;
      r.truncated = true;
      continue;
    }
    out[n++] = ObstaclePoint{static_cast<float>(origin + (c.ix + 0.5) * res),
                             static_cast<float>(origin + (c.iy + 0.5) * res), c.max_z_m};
  }
  if (r.truncated) ++counters_.truncated;
  ++counters_.batches;
  kc_.last_points = n;
  kc_.last_cost_ns = static_cast<std::uint64_t>(mono_ns() - t0);
  if (close_range_) {
    const MonoTimeNs t1 = mono_ns();
    measure_close_range(stamp_ns, fr.points);
    kc_.last_close_range_cost_ns = static_cast<std::uint64_t>(mono_ns() - t1);
    r.close_range_min_distance_m = last_close_range_.min_distance_m;
  }
  r.robot_pixels = fr.count(depth::PixelClass::kRobot) + fr.robot_left;  // in view
  r.robot_misfit_pixels = fr.robot_misfit();
  r.status = AcquireResult::Status::kBatch;
  r.point_count = n;
  r.stamp_ns = stamp_ns;
  return report(r, SensorFault::kNone);
}

}  // namespace safetrack::drivers::kinect
