#include "safetrack/depth/kinect_camera.hpp"

#include <libfreenect.h>
#include <sys/time.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>

namespace safetrack::depth {
namespace {

constexpr double kA = -0.0030711016;
constexpr double kB = 3.3309495161;
constexpr double kMaxDepthM = 20.0;  // beyond this the approximation is meaningless

freenect_context* as_ctx(void* p) {
  return static_cast<freenect_context*>(p);
}
freenect_device* as_dev(void* p) {
  return static_cast<freenect_device*>(p);
}

}  // namespace

struct KinectCallback {
  static void depth(freenect_device* dev, void* data, std::uint32_t timestamp) {
    auto* self = static_cast<KinectCamera*>(freenect_get_user(dev));
    if (self != nullptr) self->deliver(static_cast<const std::uint16_t*>(data), timestamp);
  }
};

std::uint16_t kinect_raw_to_mm(std::uint16_t raw) {
  if (raw >= kKinectRawNoValue) return 0;
  const double denom = raw * kA + kB;
  if (denom <= 1.0 / kMaxDepthM) return 0;
  return static_cast<std::uint16_t>(std::lround(1000.0 / denom));
}

std::uint16_t kinect_mm_to_raw(std::uint16_t mm) {
  if (mm == 0) return kKinectRawNoValue;
  const double r = (1000.0 / mm - kB) / kA;
  const long lo = std::clamp(static_cast<long>(std::floor(r)), 0L, 2046L);
  const long hi = std::clamp(lo + 1, 0L, 2046L);
  const auto err = [mm](long raw) {
    const std::uint16_t z = kinect_raw_to_mm(static_cast<std::uint16_t>(raw));
    return z == 0 ? 1e9 : std::abs(static_cast<double>(z) - mm);
  };
  return static_cast<std::uint16_t>(err(hi) < err(lo) ? hi : lo);
}

Status<std::string> write_fakenect_recording(const std::string& dir,
                                             std::span<const std::vector<std::uint16_t>> frames_mm,
                                             double period_s, std::uint32_t first_timestamp,
                                             std::uint32_t ticks_per_frame) {
  using U = Unexpected<std::string>;
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return U{"cannot create '" + dir + "': " + ec.message()};
  std::ofstream index(std::filesystem::path(dir) / "INDEX.txt");
  if (!index) return U{"cannot write '" + dir + "/INDEX.txt'"};
  const std::size_t n = static_cast<std::size_t>(kKinectWidth) * kKinectHeight;
  std::vector<std::uint16_t> raw(n);
  for (std::size_t f = 0; f < frames_mm.size(); ++f) {
    if (frames_mm[f].size() != n) return U{"frame " + std::to_string(f) + " is not 640 x 480"};
    char name[96];
    std::snprintf(name, sizeof(name), "d-%.6f-%u.pgm", 1000.0 + static_cast<double>(f) * period_s,
                  first_timestamp + static_cast<std::uint32_t>(f) * ticks_per_frame);
    std::transform(frames_mm[f].begin(), frames_mm[f].end(), raw.begin(), kinect_mm_to_raw);
    std::ofstream out(std::filesystem::path(dir) / name, std::ios::binary);
    out << "P5 640 480 65535\n";
    out.write(reinterpret_cast<const char*>(raw.data()),
              static_cast<std::streamsize>(raw.size() * sizeof(std::uint16_t)));
    if (!out) return U{"cannot write '" + std::string(name) + "'"};
    index << name << '\n';
  }
  return {};
}

Expected<std::unique_ptr<KinectCamera>, std::string> KinectCamera::open(int index) {
  return open_device(index, nullptr);
}

Expected<std::unique_ptr<KinectCamera>, std::string> KinectCamera::open_by_serial(
    const std::string& serial) {
  return open_device(0, &serial);
}

Expected<std::unique_ptr<KinectCamera>, std::string> KinectCamera::open_device(
    int index, const std::string* serial) {
  using U = Unexpected<std::string>;
  const std::string what =
      serial != nullptr ? "Kinect '" + *serial + "'" : "Kinect " + std::to_string(index);
  std::unique_ptr<KinectCamera> cam(new KinectCamera());
  cam->raw_.assign(static_cast<std::size_t>(kKinectWidth) * kKinectHeight, kKinectRawNoValue);
  cam->lut_.resize(2048);
  for (std::size_t r = 0; r < cam->lut_.size(); ++r) {
    cam->lut_[r] = kinect_raw_to_mm(static_cast<std::uint16_t>(r));
  }
  freenect_context* ctx = nullptr;
  if (freenect_init(&ctx, nullptr) < 0 || ctx == nullptr) return U{"freenect_init failed"};
  cam->ctx_ = ctx;
  freenect_set_log_level(ctx, FREENECT_LOG_ERROR);
  freenect_select_subdevices(ctx, FREENECT_DEVICE_CAMERA);
  const int count = freenect_num_devices(ctx);
  if (serial == nullptr ? count <= index : count <= 0) {
    return U{what + " not found (" + std::to_string(count) + " devices)"};
  }
  freenect_device* dev = nullptr;
  const int opened = serial != nullptr
                         ? freenect_open_device_by_camera_serial(ctx, &dev, serial->c_str())
                         : freenect_open_device(ctx, &dev, index);
  if (opened < 0 || dev == nullptr) return U{"cannot open " + what};
  cam->dev_ = dev;
  freenect_set_user(dev, cam.get());
  freenect_set_depth_callback(dev, &KinectCallback::depth);
  const freenect_frame_mode mode =
      freenect_find_depth_mode(FREENECT_RESOLUTION_MEDIUM, FREENECT_DEPTH_11BIT);
  if (!mode.is_valid || freenect_set_depth_mode(dev, mode) < 0) {
    return U{what + ": 640x480 11-bit depth mode refused"};
  }
  if (freenect_start_depth(dev) < 0) return U{what + ": no depth"};
  return cam;
}

KinectCamera::~KinectCamera() {
  if (dev_ != nullptr) {
    freenect_stop_depth(as_dev(dev_));
    freenect_close_device(as_dev(dev_));
  }
  if (ctx_ != nullptr) freenect_shutdown(as_ctx(ctx_));
}

void KinectCamera::deliver(const std::uint16_t* raw, std::uint32_t timestamp) {
  if (fresh_) ++counters_.overwritten;
  std::memcpy(raw_.data(), raw, raw_.size() * sizeof(std::uint16_t));
  raw_timestamp_ = timestamp;
  fresh_ = true;
}

KinectCamera::Poll KinectCamera::poll(int timeout_ms, std::span<std::uint16_t> depth_mm,
                                      std::uint32_t& device_timestamp) {
  if (!fresh_) {
    timeval tv{timeout_ms / 1000, (timeout_ms % 1000) * 1000};
    if (freenect_process_events_timeout(as_ctx(ctx_), &tv) < 0) {
      ++counters_.errors;
      return Poll::kError;
    }
  }
  if (!fresh_ || depth_mm.size() != raw_.size()) return Poll::kNoFrame;
  for (std::size_t i = 0; i < raw_.size(); ++i) depth_mm[i] = lut_[raw_[i] & 0x7FFU];
  device_timestamp = raw_timestamp_;
  fresh_ = false;
  ++counters_.frames;
  return Poll::kFrame;
}

}  // namespace safetrack::depth
