#pragma once
// Kinect v1 depth through libfreenect (and its fakenect replay library): raw 11-bit disparity in,
// millimetres out, ready for SelfFilter. libfreenect stays out of this header.
//
// Debian's fakenect (0.5.3) only replays FREENECT_DEPTH_11BIT, so the camera is always opened in
// that mode and converted here with the common approximation
//   z [m] = 1 / (raw * -0.0030711016 + 3.3309495161)   for raw < 2047 (2047 = no reading),
// the same for a real Kinect. Replay: run the process with
//   LD_LIBRARY_PATH=/usr/lib/x86_64-linux-gnu/fakenect FAKENECT_PATH=<dir> FAKENECT_LOOP=0
// (fakenect serves one recording per process: one camera per driver process).
//
// Not thread-safe: one thread opens, polls and closes. poll() never allocates.
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "safetrack/core/expected.hpp"

namespace safetrack::depth {

inline constexpr int kKinectWidth = 640;
inline constexpr int kKinectHeight = 480;
inline constexpr std::uint16_t kKinectRawNoValue = 2047;

/// Raw 11-bit disparity -> depth along the optical axis [mm], 0 = no reading (2047, or a raw
/// value beyond the model's range).
std::uint16_t kinect_raw_to_mm(std::uint16_t raw);
/// The raw value whose depth is nearest `mm` (kKinectRawNoValue for 0), for simulated recordings.
std::uint16_t kinect_mm_to_raw(std::uint16_t mm);

/// Writes a fakenect recording: `dir`/INDEX.txt and one d-<host s>-<device ts>.pgm per frame
/// (header "P5 640 480 65535\n", raw u16 in host byte order), frames `period_s` apart, device
/// timestamps start + i * ticks_per_frame. `frames_mm` are 640 x 480 depth images in mm.
Status<std::string> write_fakenect_recording(const std::string& dir,
                                             std::span<const std::vector<std::uint16_t>> frames_mm,
                                             double period_s = 1.0 / 30.0,
                                             std::uint32_t first_timestamp = 1000,
                                             std::uint32_t ticks_per_frame = 1000);

struct KinectCounters {
  std::uint64_t frames{0};       ///< depth frames delivered by poll()
  std::uint64_t overwritten{0};  ///< frames that arrived before the previous one was taken
  std::uint64_t errors{0};       ///< libfreenect event errors (end of a replay included)
};

class KinectCamera {
 public:
  /// Opens device `index` in 640 x 480 11-bit depth mode and starts streaming.
  static Expected<std::unique_ptr<KinectCamera>, std::string> open(int index = 0);
  /// Same for the device with camera serial `serial` (freenect_open_device_by_camera_serial).
  static Expected<std::unique_ptr<KinectCamera>, std::string> open_by_serial(
      const std::string& serial);
  ~KinectCamera();
  KinectCamera(const KinectCamera&) = delete;
  KinectCamera& operator=(const KinectCamera&) = delete;

  enum class Poll : std::uint8_t { kFrame, kNoFrame, kError };
  /// Pumps libfreenect's events once (at most timeout_ms on hardware; fakenect instead sleeps
  /// the recorded gap). kFrame: a new frame was converted into `depth_mm` (640 x 480, mm, 0 =
  /// none) with its device timestamp. kError: libfreenect failed (or the replay ended).
  Poll poll(int timeout_ms, std::span<std::uint16_t> depth_mm, std::uint32_t& device_timestamp);

  const KinectCounters& counters() const { return counters_; }

 private:
  KinectCamera() = default;
  static Expected<std::unique_ptr<KinectCamera>, std::string> open_device(
      int index, const std::string* serial);
  friend struct KinectCallback;
  void deliver(const std::uint16_t* raw, std::uint32_t timestamp);

  void* ctx_{nullptr};              ///< freenect_context*
  void* dev_{nullptr};              ///< freenect_device*
  std::vector<std::uint16_t> raw_;  ///< latest raw frame (copied in the callback)
  std::uint32_t raw_timestamp_{0};
  bool fresh_{false};
  std::vector<std::uint16_t> lut_;  ///< raw -> mm, 2048 entries
  KinectCounters counters_;
};

}  // namespace safetrack::depth
