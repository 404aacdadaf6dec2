// safetrack-kinect-pump INDEX [--loop]: opens Kinect INDEX through libfreenect (run it with
// fakenect's libfreenect on LD_LIBRARY_PATH and FAKENECT_PATH to replay a recording) and writes
// every depth frame to stdout as a PumpFrameHeader and 640 x 480 u16 millimetres
// (kinect_driver.hpp). Started by KinectDriver for a replay_path. On a libfreenect error (with
// Debian's fakenect 0.5.3: the end of the recording, it does not loop) it exits, or with --loop
// reopens the device at once (fakenect then replays from the start). Also exits when stdout
// closes or the parent dies.
#include <signal.h>
#include <sys/prctl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <string_view>
#include <vector>

#include "safetrack/drivers/kinect/kinect_driver.hpp"

namespace {

bool write_all(const void* data, std::size_t size) {
  const auto* p = static_cast<const char*>(data);
  while (size > 0) {
    const ssize_t n = ::write(STDOUT_FILENO, p, size);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    p += n;
    size -= static_cast<std::size_t>(n);
  }
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace safetrack;
  prctl(PR_SET_PDEATHSIG, SIGTERM);
  if (getppid() == 1) return 1;  // parent already gone
  const int index = argc > 1 ? std::atoi(argv[1]) : 0;
  const bool loop = argc > 2 && std::string_view(argv[2]) == "--loop";
  auto cam = depth::KinectCamera::open(index);
  if (!cam) {
    std::fprintf(stderr, "safetrack-kinect-pump: %s\n", cam.error().c_str());
    return 2;
  }
  std::vector<std::uint16_t> depth(static_cast<std::size_t>(depth::kKinectWidth) *
                                   depth::kKinectHeight);
  for (;;) {
    drivers::kinect::PumpFrameHeader h;
    switch ((*cam)->poll(100, depth, h.device_timestamp)) {
      case depth::KinectCamera::Poll::kFrame:
        if (!write_all(&h, sizeof(h)) ||
            !write_all(depth.data(), depth.size() * sizeof(std::uint16_t))) {
          return 0;
        }
        break;
      case depth::KinectCamera::Poll::kNoFrame:
        break;
      case depth::KinectCamera::Poll::kError:
        if (loop) {
          cam->reset();  // close before reopening: fakenect's state is global
          cam = depth::KinectCamera::open(index);
          if (cam) break;
          std::fprintf(stderr, "safetrack-kinect-pump: reopen: %s\n", cam.error().c_str());
          return 2;
        }
        std::fprintf(stderr, "safetrack-kinect-pump: libfreenect error (or replay ended)\n");
        return 3;
    }
  }
}
