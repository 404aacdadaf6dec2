#include "safetrack/ipc/can/can_socket.hpp"

#include <fcntl.h>
#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <net/if_arp.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <ctime>

namespace safetrack::ipc::can {
namespace {

std::string errno_text(int err) {
  char buf[128];
  // GNU strerror_r returns the message (possibly not in buf).
  return std::string(strerror_r(err, buf, sizeof buf));
}

Unexpected<CanError> fail(CanErrc code, int err, std::string message) {
  if (err != 0) message += " (" + errno_text(err) + ")";
  return Unexpected{CanError{code, err, std::move(message)}};
}

std::int64_t realtime_now_ns() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

class FdGuard {
 public:
  explicit FdGuard(int fd) : fd_(fd) {}
  ~FdGuard() {
    if (fd_ >= 0) ::close(fd_);
  }
  FdGuard(const FdGuard&) = delete;
  FdGuard& operator=(const FdGuard&) = delete;
  int get() const { return fd_; }
  int release() {
    const int fd = fd_;
    fd_ = -1;
    return fd;
  }

 private:
  int fd_;
};

bool fill_ifreq(ifreq& ifr, std::string_view name) {
  std::memset(&ifr, 0, sizeof ifr);
  if (name.empty() || name.size() >= IFNAMSIZ) return false;
  std::memcpy(ifr.ifr_name, name.data(), name.size());
  return true;
}

}  // namespace

std::string_view to_string(CanErrc code) noexcept {
  switch (code) {
    case CanErrc::kInvalidParams:
      return "invalid_params";
    case CanErrc::kNoCanSupport:
      return "no_can_support";
    case CanErrc::kSocket:
      return "socket";
    case CanErrc::kNoSuchInterface:
      return "no_such_interface";
    case CanErrc::kNotCanInterface:
      return "not_can_interface";
    case CanErrc::kInterfaceDown:
      return "interface_down";
    case CanErrc::kNoCarrier:
      return "no_carrier";
    case CanErrc::kSocketOption:
      return "socket_option";
    case CanErrc::kBind:
      return "bind";
    case CanErrc::kThread:
      return "thread";
  }
  return "unknown";
}

std::string_view to_string(BusState state) noexcept {
  switch (state) {
    case BusState::kErrorActive:
      return "error_active";
    case BusState::kErrorWarning:
      return "error_warning";
    case BusState::kErrorPassive:
      return "error_passive";
    case BusState::kBusOff:
      return "bus_off";
  }
  return "unknown";
}

CanResult<CanSocket> CanSocket::open(std::string_view interface, const CanSocketOptions& options) {
  const std::string name(interface);
  ifreq ifr{};
  if (!fill_ifreq(ifr, interface)) {
    return fail(CanErrc::kInvalidParams, 0,
                "CAN interface name '" + name + "' is empty or longer than 15 characters");
  }
  int type = SOCK_RAW | SOCK_CLOEXEC;
  if (options.nonblocking) type |= SOCK_NONBLOCK;
  FdGuard fd(::socket(PF_CAN, type, CAN_RAW));
  if (fd.get() < 0) {
    const int err = errno;
    if (err == EAFNOSUPPORT) {
      return fail(CanErrc::kNoCanSupport, err,
                  "socket(PF_CAN, SOCK_RAW, CAN_RAW) failed: this kernel has no CAN support "
                  "(CONFIG_CAN, module can.ko); load it with 'modprobe can can-raw' or run on a "
                  "kernel with SocketCAN");
    }
    if (err == EPROTONOSUPPORT) {
      return fail(CanErrc::kNoCanSupport, err,
                  "socket(PF_CAN, SOCK_RAW, CAN_RAW) failed: raw CAN protocol missing (module "
                  "can-raw.ko); load it with 'modprobe can-raw'");
    }
    return fail(CanErrc::kSocket, err, "socket(PF_CAN, SOCK_RAW, CAN_RAW) failed");
  }

  InterfaceInfo info;
  info.name = name;
  if (::ioctl(fd.get(), SIOCGIFINDEX, &ifr) < 0) {
    const int err = errno;
    if (err == ENODEV) {
      return fail(CanErrc::kNoSuchInterface, err,
                  "CAN interface '" + name + "' does not exist (check 'ip link show')");
    }
    return fail(CanErrc::kNoSuchInterface, err, "SIOCGIFINDEX of '" + name + "' failed");
  }
  info.index = ifr.ifr_ifindex;

  fill_ifreq(ifr, interface);
  if (::ioctl(fd.get(), SIOCGIFHWADDR, &ifr) < 0) {
    return fail(CanErrc::kNotCanInterface, errno, "SIOCGIFHWADDR of '" + name + "' failed");
  }
  if (ifr.ifr_hwaddr.sa_family != ARPHRD_CAN) {
    return fail(CanErrc::kNotCanInterface, 0,
                "interface '" + name + "' is not a CAN device (link type " +
                    std::to_string(ifr.ifr_hwaddr.sa_family) + ", expected ARPHRD_CAN " +
                    std::to_string(ARPHRD_CAN) + ")");
  }

  fill_ifreq(ifr, interface);
  if (::ioctl(fd.get(), SIOCGIFFLAGS, &ifr) < 0) {
    return fail(CanErrc::kInterfaceDown, errno, "SIOCGIFFLAGS of '" + name + "' failed");
  }
  info.flags = static_cast<unsigned short>(ifr.ifr_flags);
  if (!(info.flags & IFF_UP)) {
    return fail(
        CanErrc::kInterfaceDown, 0,
        "CAN interface '" + name + "' is down (set the bitrate and 'ip link set " + name + " up')");
  }
  if (!(info.flags & IFF_RUNNING)) {
    return fail(CanErrc::kNoCarrier, 0,
                "CAN interface '" + name +
                    "' is up but not running (no carrier: controller bus-off or stopped; "
                    "configure 'restart-ms' or restart it)");
  }

  fill_ifreq(ifr, interface);
  if (::ioctl(fd.get(), SIOCGIFMTU, &ifr) == 0) info.mtu = ifr.ifr_mtu;
  fill_ifreq(ifr, interface);
  if (::ioctl(fd.get(), SIOCGIFTXQLEN, &ifr) == 0) info.tx_queue_len = ifr.ifr_qlen;
  if (info.tx_queue_len > kRecommendedMaxTxQueueLen) {
    info.warnings.push_back(
        "CAN interface '" + name + "' has txqueuelen " + std::to_string(info.tx_queue_len) +
        " (more than " + std::to_string(kRecommendedMaxTxQueueLen) +
        "): frames may wait in the device queue during bus errors; consider 'ip link set " + name +
        " txqueuelen 4' (irrelevant for vcan, which has no queue)");
  }

  // No data frames for a sender: an empty filter list.
  if (!options.receive_data_frames) {
    if (::setsockopt(fd.get(), SOL_CAN_RAW, CAN_RAW_FILTER, nullptr, 0) < 0) {
      return fail(CanErrc::kSocketOption, errno, "setsockopt(CAN_RAW_FILTER) failed");
    }
  }
  if (options.receive_error_frames) {
    const can_err_mask_t mask = CAN_ERR_MASK;
    if (::setsockopt(fd.get(), SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &mask, sizeof mask) < 0) {
      return fail(CanErrc::kSocketOption, errno, "setsockopt(CAN_RAW_ERR_FILTER) failed");
    }
  }
  if (options.sndbuf_bytes >= 0) {
    // The kernel doubles the request and raises it to its minimum (SOCK_MIN_SNDBUF, a few
    // frames): asking for 0 or 1 byte gives that minimum.
    const int request = options.sndbuf_bytes == 0 ? 1 : options.sndbuf_bytes;
    if (::setsockopt(fd.get(), SOL_SOCKET, SO_SNDBUF, &request, sizeof request) < 0) {
      return fail(CanErrc::kSocketOption, errno, "setsockopt(SO_SNDBUF) failed");
    }
  }
  int sndbuf = 0;
  socklen_t len = sizeof sndbuf;
  if (::getsockopt(fd.get(), SOL_SOCKET, SO_SNDBUF, &sndbuf, &len) == 0) {
    info.sndbuf_bytes = sndbuf;
  }
  if (options.kernel_timestamps) {
    const int on = 1;
    if (::setsockopt(fd.get(), SOL_SOCKET, SO_TIMESTAMPNS, &on, sizeof on) < 0) {
      return fail(CanErrc::kSocketOption, errno, "setsockopt(SO_TIMESTAMPNS) failed");
    }
  }

  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = info.index;
  if (::bind(fd.get(), reinterpret_cast<const sockaddr*>(&addr), sizeof addr) < 0) {
    return fail(CanErrc::kBind, errno, "bind() to CAN interface '" + name + "' failed");
  }
  return CanSocket(fd.release(), std::move(info));
}

CanSocket CanSocket::adopt(int fd, std::string_view name) {
  InterfaceInfo info;
  info.name = std::string(name);
  info.flags = IFF_UP | IFF_RUNNING;
  info.mtu = CAN_MTU;
  return CanSocket(fd, std::move(info));
}

CanSocket::CanSocket(CanSocket&& other) noexcept
    : fd_(std::exchange(other.fd_, -1)), info_(std::move(other.info_)) {}

CanSocket& CanSocket::operator=(CanSocket&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = std::exchange(other.fd_, -1);
    info_ = std::move(other.info_);
  }
  return *this;
}

CanSocket::~CanSocket() {
  if (fd_ >= 0) ::close(fd_);
}

int CanSocket::send(const CanFrame& frame) noexcept {
  can_frame f{};
  f.can_id =
      frame.extended ? ((frame.id & CAN_EFF_MASK) | CAN_EFF_FLAG) : (frame.id & CAN_SFF_MASK);
  f.can_dlc = frame.length > CAN_MAX_DLEN ? CAN_MAX_DLEN : frame.length;
  std::memcpy(f.data, frame.data.data(), f.can_dlc);
  for (;;) {
    const ssize_t n = ::send(fd_, &f, sizeof f, MSG_DONTWAIT | MSG_NOSIGNAL);
    if (n == static_cast<ssize_t>(sizeof f)) return 0;
    if (n < 0 && errno == EINTR) continue;
    return n < 0 ? errno : EIO;
  }
}

int CanSocket::receive(CanFrame& out, int timeout_ms, std::int64_t* stamp_ns) noexcept {
  if (timeout_ms != 0) {
    pollfd p{fd_, POLLIN, 0};
    int r = 0;
    do {
      r = ::poll(&p, 1, timeout_ms);
    } while (r < 0 && errno == EINTR);
    if (r < 0) return errno;
    if (r == 0) return EAGAIN;
  }
  can_frame f{};
  iovec iov{&f, sizeof f};
  alignas(cmsghdr) char control[CMSG_SPACE(sizeof(timespec))];
  msghdr msg{};
  msg.msg_iov = &iov;
  msg.msg_iovlen = 1;
  msg.msg_control = control;
  msg.msg_controllen = sizeof control;
  ssize_t n = 0;
  do {
    n = ::recvmsg(fd_, &msg, MSG_DONTWAIT);
  } while (n < 0 && errno == EINTR);
  if (n < 0) return errno == EWOULDBLOCK ? EAGAIN : errno;
  if (n != static_cast<ssize_t>(sizeof f)) return EMSGSIZE;  // e.g. a CAN FD frame
  out = CanFrame{};
  out.error_frame = (f.can_id & CAN_ERR_FLAG) != 0;
  out.extended = (f.can_id & CAN_EFF_FLAG) != 0;
  out.id = out.error_frame ? (f.can_id & CAN_ERR_MASK)
                           : (out.extended ? (f.can_id & CAN_EFF_MASK) : (f.can_id & CAN_SFF_MASK));
  out.length = f.can_dlc > CAN_MAX_DLEN ? CAN_MAX_DLEN : f.can_dlc;
  std::memcpy(out.data.data(), f.data, out.length);
  if (stamp_ns != nullptr) {
    *stamp_ns = 0;
    for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c != nullptr; c = CMSG_NXTHDR(&msg, c)) {
      if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SO_TIMESTAMPNS) {
        timespec ts{};
        std::memcpy(&ts, CMSG_DATA(c), sizeof ts);
        *stamp_ns = static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
      }
    }
    if (*stamp_ns == 0) *stamp_ns = realtime_now_ns();
  }
  return 0;
}

ErrorFrameInfo classify_error_frame(const CanFrame& frame) noexcept {
  ErrorFrameInfo info;
  if (!frame.error_frame) return info;
  const std::uint32_t cls = frame.id;
  const std::uint8_t ctrl = frame.length > 1 ? frame.data[1] : 0;
  info.bus_off = (cls & CAN_ERR_BUSOFF) != 0;
  info.restarted = (cls & CAN_ERR_RESTARTED) != 0;
  info.tx_timeout = (cls & CAN_ERR_TX_TIMEOUT) != 0;
  info.no_ack = (cls & CAN_ERR_ACK) != 0;
  info.bus_error = (cls & (CAN_ERR_PROT | CAN_ERR_BUSERROR | CAN_ERR_TRX)) != 0;
  if (cls & CAN_ERR_CRTL) {
    info.error_passive = (ctrl & (CAN_ERR_CRTL_RX_PASSIVE | CAN_ERR_CRTL_TX_PASSIVE)) != 0;
    info.error_warning = (ctrl & (CAN_ERR_CRTL_RX_WARNING | CAN_ERR_CRTL_TX_WARNING)) != 0;
    info.back_to_active = (ctrl & CAN_ERR_CRTL_ACTIVE) != 0;
    info.tx_overflow = (ctrl & CAN_ERR_CRTL_TX_OVERFLOW) != 0;
  }
  return info;
}

BusState next_bus_state(BusState current, const ErrorFrameInfo& info) noexcept {
  if (info.bus_off) return BusState::kBusOff;
  if (info.restarted || info.back_to_active) return BusState::kErrorActive;
  if (current == BusState::kBusOff) return current;  // only a restart leaves bus-off
  if (info.error_passive) return BusState::kErrorPassive;
  if (info.error_warning) return BusState::kErrorWarning;
  return current;
}

}  // namespace safetrack::ipc::can
