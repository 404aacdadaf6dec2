#pragma once
// A SocketCAN raw socket (socket(PF_CAN, SOCK_RAW, CAN_RAW)) bound to one interface, with the
// link checks a safety sender needs at start-up, and the classification of CAN error frames.
// Errors are values: a kernel without CAN (EAFNOSUPPORT) is CanErrc::kNoCanSupport, never a
// crash or an exception.
#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "safetrack/core/expected.hpp"

namespace safetrack::ipc::can {

enum class CanErrc : std::uint8_t {
  kInvalidParams,    ///< CanParams out of range or contradictory
  kNoCanSupport,     ///< socket(PF_CAN, SOCK_RAW, CAN_RAW) failed: EAFNOSUPPORT (no can.ko)
                     ///< or EPROTONOSUPPORT (no can-raw.ko)
  kSocket,           ///< another socket() failure (EMFILE, EPERM, ...)
  kNoSuchInterface,  ///< no interface of that name (ENODEV)
  kNotCanInterface,  ///< the interface exists but is not a CAN device (ARPHRD_CAN)
  kInterfaceDown,    ///< the interface is not up (ip link set <if> up)
  kNoCarrier,        ///< up but not running: no carrier, e.g. bus-off without restart
  kSocketOption,     ///< setsockopt() failed
  kBind,             ///< bind() failed
  kThread,           ///< the sender thread could not start
};
/// Short stable name, e.g. "no_can_support".
std::string_view to_string(CanErrc code) noexcept;

struct CanError {
  CanErrc code{CanErrc::kInvalidParams};
  int sys_errno{0};     ///< errno of the failing call, 0 if none
  std::string message;  ///< what failed and what to check
};

template <typename T>
using CanResult = Expected<T, CanError>;
using CanStatus = Status<CanError>;

/// A classic CAN frame, independent of <linux/can.h>.
struct CanFrame {
  std::uint32_t id{0};  ///< 11-bit (or 29-bit if extended) id, or error class bits
  bool extended{false};
  bool error_frame{false};  ///< a CAN error frame (CAN_ERR_FLAG), only ever received
  std::uint8_t length{0};   ///< 0..8
  std::array<std::uint8_t, 8> data{};
  std::span<const std::uint8_t> bytes() const noexcept { return {data.data(), length}; }
};

/// What open() found out about the interface.
struct InterfaceInfo {
  std::string name;
  int index{0};
  unsigned flags{0};                  ///< SIOCGIFFLAGS
  int mtu{0};                         ///< 16 classic CAN, 72 CAN FD capable
  int tx_queue_len{-1};               ///< SIOCGIFTXQLEN, -1 if unknown
  int sndbuf_bytes{-1};               ///< effective SO_SNDBUF after the request, -1 if unknown
  std::vector<std::string> warnings;  ///< worth logging, e.g. a long tx queue
};

/// Above this device tx queue length, open() adds a warning: frames may wait in the queue.
inline constexpr int kRecommendedMaxTxQueueLen = 10;

struct CanSocketOptions {
  bool receive_data_frames{false};  ///< false: no data frames are received (sender socket)
  bool receive_error_frames{true};  ///< CAN_RAW_ERR_FILTER = all error classes
  int sndbuf_bytes{0};              ///< SO_SNDBUF request; 0 = kernel minimum; <0 = leave
  bool nonblocking{true};
  bool kernel_timestamps{false};  ///< SO_TIMESTAMPNS: receive() stamps with the kernel's time
};

/// Owns one bound raw CAN socket.
class CanSocket {
 public:
  /// Opens, checks the interface (exists, is CAN, is up and running), sets the options, binds.
  static CanResult<CanSocket> open(std::string_view interface, const CanSocketOptions& options);
  /// Takes ownership of an already open descriptor that reads and writes struct can_frame
  /// (tests use one end of an AF_UNIX datagram socket pair).
  static CanSocket adopt(int fd, std::string_view name);

  CanSocket(CanSocket&& other) noexcept;
  CanSocket& operator=(CanSocket&& other) noexcept;
  CanSocket(const CanSocket&) = delete;
  CanSocket& operator=(const CanSocket&) = delete;
  ~CanSocket();

  int fd() const noexcept { return fd_; }
  const InterfaceInfo& info() const noexcept { return info_; }

  /// Sends one frame without blocking. @return 0, or the errno of the failure (ENOBUFS when the
  /// device queue is full, EAGAIN when the socket buffer is full, ENETDOWN, ...).
  int send(const CanFrame& frame) noexcept;
  /// Receives one frame, waiting up to `timeout_ms` (0: only if one is waiting, -1: forever).
  /// `stamp_ns`, if given, gets the CLOCK_REALTIME receive time: the kernel's with
  /// kernel_timestamps, else the time receive() returned.
  /// @return 0 with `out` filled, EAGAIN if none came in time, or another errno.
  int receive(CanFrame& out, int timeout_ms = 0, std::int64_t* stamp_ns = nullptr) noexcept;

 private:
  CanSocket(int fd, InterfaceInfo info) : fd_(fd), info_(std::move(info)) {}
  int fd_{-1};
  InterfaceInfo info_;
};

// ---------------------------------------------------------------------------------------------
// Error frames

/// CAN controller error state (ISO 11898-1 fault confinement).
enum class BusState : std::uint8_t { kErrorActive, kErrorWarning, kErrorPassive, kBusOff };
std::string_view to_string(BusState state) noexcept;

/// What one error frame says.
struct ErrorFrameInfo {
  bool bus_off{false};         ///< CAN_ERR_BUSOFF
  bool restarted{false};       ///< CAN_ERR_RESTARTED (after bus-off)
  bool error_passive{false};   ///< CAN_ERR_CRTL with RX/TX_PASSIVE
  bool error_warning{false};   ///< CAN_ERR_CRTL with RX/TX_WARNING
  bool back_to_active{false};  ///< CAN_ERR_CRTL_ACTIVE
  bool tx_overflow{false};     ///< CAN_ERR_CRTL_TX_OVERFLOW
  bool tx_timeout{false};      ///< CAN_ERR_TX_TIMEOUT
  bool no_ack{false};          ///< CAN_ERR_ACK: nobody acknowledged (receiver absent?)
  bool bus_error{false};       ///< CAN_ERR_PROT / CAN_ERR_BUSERROR / CAN_ERR_TRX
};
ErrorFrameInfo classify_error_frame(const CanFrame& frame) noexcept;

/// Next bus state after an error frame.
BusState next_bus_state(BusState current, const ErrorFrameInfo& info) noexcept;

}  // namespace safetrack::ipc::can
