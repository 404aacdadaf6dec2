#pragma once
// A non-blocking TCP client socket for the driver: connect in the background, send and receive
// without ever waiting, and the kernel's receive time stamp of the data (SO_TIMESTAMPNS,
// converted to CLOCK_MONOTONIC) so that time stamps do not depend on when acquire() runs.
#include <netinet/in.h>

#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

#include "safetrack/core/expected.hpp"
#include "safetrack/core/types.hpp"

namespace safetrack::drivers::hokuyo::detail {

enum class TcpError : std::uint8_t {
  kSocket,       ///< socket()/setsockopt() failed
  kRefused,      ///< ECONNREFUSED: host up, nothing listening on the port
  kUnreachable,  ///< ENETUNREACH/EHOSTUNREACH/ETIMEDOUT from the kernel
  kConnect,      ///< any other connect error
  kClosed,       ///< the peer closed the connection
  kReset,        ///< ECONNRESET / EPIPE
  kIo,           ///< any other read/write error
};

/// Parses a numeric IPv4 address (no name resolution: it could block).
bool parse_ipv4(std::string_view host, std::uint16_t port, sockaddr_in& out);

/// CLOCK_MONOTONIC now [ns].
MonoTimeNs monotonic_now_ns();

class TcpClient {
 public:
  enum class Progress : std::uint8_t { kInProgress, kConnected };

  TcpClient() = default;
  ~TcpClient() { close(); }
  TcpClient(const TcpClient&) = delete;
  TcpClient& operator=(const TcpClient&) = delete;

  /// Starts a non-blocking connect (closing any previous socket).
  Status<TcpError> start_connect(const sockaddr_in& addr);
  /// Checks the connect without waiting.
  Expected<Progress, TcpError> poll_connect();

  /// Sends what the socket takes now. @return bytes sent (0 if the buffer is full).
  Expected<std::size_t, TcpError> send(std::span<const std::byte> bytes);

  struct Received {
    std::size_t bytes{0};     ///< 0: nothing available now
    MonoTimeNs kernel_ns{0};  ///< receive time of the newest data read, 0 if unknown
  };
  /// Reads what is available now into `buffer`.
  Expected<Received, TcpError> receive(std::span<std::byte> buffer);

  void close();
  bool is_open() const { return fd_ >= 0; }
  int fd() const { return fd_; }
  /// Whether the kernel accepted SO_TIMESTAMPNS on the socket.
  bool has_kernel_stamps() const { return kernel_stamps_; }

 private:
  int fd_{-1};
  bool kernel_stamps_{false};
};

}  // namespace safetrack::drivers::hokuyo::detail
