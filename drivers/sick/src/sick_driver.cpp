#include "safetrack/drivers/sick/sick_driver.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <ctime>

namespace safetrack::drivers::sick {
namespace {

MonoTimeNs seconds_ns(double s) {
  return static_cast<MonoTimeNs>(std::llround(s * 1e9));
}

MonoTimeNs clock_ns(clockid_t id) {
  timespec ts{};
  clock_gettime(id, &ts);
  return static_cast<MonoTimeNs>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

std::size_t framer_capacity(const SickParams& p) {
  const auto beams = static_cast<std::size_t>(std::max(p.max_beams, 1));
  return std::max<std::size_t>(65536,
                               max_scan_frame_bytes(beams, 10, encoding_of(p.protocol)) + 4096);
}

DeviceClockParams sick_clock(DeviceClockParams p) {
  p.tick_rate_hz = 1.0e6;                 // microseconds
  p.wrap_ticks = std::uint64_t{1} << 32;  // u32: wraps after 71.6 minutes
  return p;
}

/// The cause every SensorDriver reports, for each way this driver fails.
SensorFault sensor_fault_of(SickFault f) {
  switch (f) {
    case SickFault::kNone:
      return SensorFault::kNone;
    case SickFault::kResolveFailed:
    case SickFault::kSocketFailed:
    case SickFault::kHostUnreachable:
    case SickFault::kConnectFailed:
      return SensorFault::kConnectFailed;
    case SickFault::kConnectRefused:
      return SensorFault::kConnectionRefused;
    case SickFault::kConnectTimeout:
    case SickFault::kAnswerTimeout:
      return SensorFault::kTimeout;
    case SickFault::kSendFailed:
    case SickFault::kConnectionClosed:
    case SickFault::kSocketError:
      return SensorFault::kConnectionLost;
    case SickFault::kProtocolMismatch:
    case SickFault::kGarbage:
      return SensorFault::kProtocolError;
    case SickFault::kLoginRejected:
      return SensorFault::kLoginRejected;
    case SickFault::kCommandRejected:
      return SensorFault::kCommandRejected;
    case SickFault::kDeviceError:
      return SensorFault::kDeviceError;
    case SickFault::kNoScans:
    case SickFault::kStall:
      return SensorFault::kNoData;
    case SickFault::kDeviceStatus:
      return SensorFault::kDeviceStatus;
    case SickFault::kWrongIdentity:
      return SensorFault::kWrongIdentity;
    case SickFault::kTooManyBeams:
      return SensorFault::kTooManyBeams;
  }
  return SensorFault::kDeviceError;  // unknown: never "none"
}

std::uint32_t status_detail(std::array<std::uint8_t, 2> s) {
  return (std::uint32_t{s[0]} << 8) | s[1];
}

SickFault connect_fault(int err) {
  switch (err) {
    case ECONNREFUSED:
      return SickFault::kConnectRefused;
    case ETIMEDOUT:
      return SickFault::kConnectTimeout;
    case EHOSTUNREACH:
    case ENETUNREACH:
      return SickFault::kHostUnreachable;
    default:
      return SickFault::kConnectFailed;
  }
}

}  // namespace

std::string_view to_string(SickState s) {
  switch (s) {
    case SickState::kIdle:
      return "idle";
    case SickState::kConnecting:
      return "connecting";
    case SickState::kIdentify:
      return "identify";
    case SickState::kLogin:
      return "login";
    case SickState::kQueryRange:
      return "query output range";
    case SickState::kStartMeasurement:
      return "start measurement";
    case SickState::kRun:
      return "run";
    case SickState::kSubscribe:
      return "subscribe";
    case SickState::kStreaming:
      return "streaming";
  }
  return "?";
}

std::string_view to_string(SickFault f) {
  switch (f) {
    case SickFault::kNone:
      return "none";
    case SickFault::kResolveFailed:
      return "host name did not resolve";
    case SickFault::kSocketFailed:
      return "socket() failed";
    case SickFault::kConnectRefused:
      return "connection refused (port closed or in use)";
    case SickFault::kConnectTimeout:
      return "connect timed out (host down or filtered)";
    case SickFault::kHostUnreachable:
      return "host unreachable";
    case SickFault::kConnectFailed:
      return "connect failed";
    case SickFault::kSendFailed:
      return "send failed";
    case SickFault::kConnectionClosed:
      return "connection closed by the device";
    case SickFault::kSocketError:
      return "socket error";
    case SickFault::kAnswerTimeout:
      return "connected, but a start-up answer timed out";
    case SickFault::kProtocolMismatch:
      return "connected, bytes arrive but none is a telegram of the configured protocol";
    case SickFault::kLoginRejected:
      return "login (SetAccessMode) rejected";
    case SickFault::kCommandRejected:
      return "start-up command rejected";
    case SickFault::kDeviceError:
      return "device error answer (sFA)";
    case SickFault::kNoScans:
      return "subscribed, but no scan arrived";
    case SickFault::kStall:
      return "scans stopped (stall)";
    case SickFault::kGarbage:
      return "too many bad telegrams in a row, or only garbage bytes";
    case SickFault::kDeviceStatus:
      return "scan reports a device error status";
    case SickFault::kWrongIdentity:
      return "DeviceIdent names another device than configured";
    case SickFault::kTooManyBeams:
      return "the device sends more beams than max_beams";
  }
  return "?";
}

SickDriver::SickDriver(const SickParams& params, const SensorMount& mount)
    : params_(params),
      enc_(encoding_of(params.protocol)),
      convention_(angle_convention(
          params.family, AngleConvention{params.custom_zero_offset_deg, params.custom_clockwise})),
      preprocessor_(params.preprocess, mount),
      plausibility_(params.plausibility),
      framer_(enc_, framer_capacity(params)),
      clock_(sick_clock(params.clock)),
      backoff_s_(params.reconnect_min_s) {
  const auto beams = static_cast<std::size_t>(std::max(params_.max_beams, 1));
  raw_.resize(beams);
  ranges_.resize(beams);
  intensities_.resize(beams);
  address_.sin_family = AF_INET;
  address_.sin_port = htons(static_cast<std::uint16_t>(std::clamp(params_.port, 0, 65535)));
  if (inet_pton(AF_INET, params_.host.c_str(), &address_.sin_addr) == 1) {
    address_ok_ = true;
  } else {
    addrinfo hints{};
    hints.ai_family = AF_INET;
    hints.ai_socktype = SOCK_STREAM;
    addrinfo* res = nullptr;
    if (getaddrinfo(params_.host.c_str(), nullptr, &hints, &res) == 0 && res != nullptr) {
      address_.sin_addr = reinterpret_cast<const sockaddr_in*>(res->ai_addr)->sin_addr;
      address_ok_ = true;
    }
    if (res != nullptr) freeaddrinfo(res);
  }
}

SickDriver::~SickDriver() {
  if (fd_ >= 0 && state_ == SickState::kStreaming) {
    // Best effort, non-blocking: tell the device to stop streaming to us.
    auto n = encode_scan_subscription(request_, enc_, false);
    if (n) (void)::send(fd_, request_.data(), *n, MSG_DONTWAIT | MSG_NOSIGNAL);
  }
  close_socket();
}

DriverCounters SickDriver::counters() const {
  const SickCounters c = sick_counters();
  DriverCounters d;
  d.batches = c.batches;
  d.faults = c.faults;
  d.malformed = c.malformed + c.bad_checksums + c.oversize;
  d.reconnects = c.reconnects;
  d.truncated = c.truncated;
  d.telegrams = c.scans;
  d.dropped_superseded = c.dropped_scans;
  return d;
}

SickCounters SickDriver::sick_counters() const {
  SickCounters c = counters_;
  const FramerCounters& f = framer_.counters();
  c.bad_checksums = f.bad_checksums;
  c.oversize = f.oversize;
  c.garbage_bytes = f.garbage_bytes;
  return c;
}

void SickDriver::close_socket() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  framer_.reset();
  framer_may_hold_ = false;
  pending_.reset();
}

void SickDriver::fault(SickFault f, MonoTimeNs now, int sys_errno) {
  last_fault_.fault = f;
  last_fault_.state = state_;
  last_fault_.sys_errno = sys_errno;
  last_fault_.at_ns = now;
  ++counters_.faults;
  reported_fault_ = sensor_fault_of(f);
  reported_detail_ = f == SickFault::kDeviceError ? last_fault_.device_error.code : 0;
  fault_in_call_ = true;
  if (f != SickFault::kStall && f != SickFault::kNoScans) fault_this_call_ = true;
  if (fd_ >= 0) {
    // The newest scan of this call (if any) is still delivered: keep it across the close.
    const auto keep = pending_;
    close_socket();
    pending_ = keep;
  }
  state_ = SickState::kIdle;
  next_attempt_ns_ = now + seconds_ns(backoff_s_);
  backoff_s_ =
      std::min(std::max(backoff_s_ * 2.0, params_.reconnect_min_s), params_.reconnect_max_s);
}

void SickDriver::start_connect(MonoTimeNs now) {
  if (counters_.connect_attempts > 0) ++counters_.reconnects;
  ++counters_.connect_attempts;
  session_has_scan_ = false;
  have_scan_counter_ = false;
  bad_run_ = 0;
  output_range_.reset();
  if (!address_ok_) {
    ++counters_.connect_failures;
    fault(SickFault::kResolveFailed, now);
    return;
  }
  fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd_ < 0) {
    ++counters_.connect_failures;
    fault(SickFault::kSocketFailed, now, errno);
    return;
  }
  const int one = 1;
  (void)setsockopt(fd_, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
  // Kernel receive stamps (CLOCK_REALTIME): the true arrival time even when the sensor thread
  // reads late. Optional: without them the read time is used.
  (void)setsockopt(fd_, SOL_SOCKET, SO_TIMESTAMPNS, &one, sizeof one);
  state_ = SickState::kConnecting;
  deadline_ns_ = now + seconds_ns(params_.connect_timeout_s);
  if (::connect(fd_, reinterpret_cast<const sockaddr*>(&address_), sizeof address_) == 0) {
    finish_connect(now);
    return;
  }
  if (errno != EINPROGRESS) {
    ++counters_.connect_failures;
    fault(connect_fault(errno), now, errno);
  }
}

void SickDriver::finish_connect(MonoTimeNs now) {
  ++counters_.connects;
  garbage_at_connect_ = framer_.counters().garbage_bytes;
  telegrams_at_connect_ = framer_.counters().telegrams;
  garbage_seen_ = garbage_at_connect_;
  telegrams_seen_ = telegrams_at_connect_;
  framer_dropped_seen_ = framer_.counters().bad_checksums + framer_.counters().oversize;
  device_name_size_ = 0;
  enter(SickState::kLogin, now);
}

std::string_view SickDriver::expected_identity() const {
  if (!params_.identity_prefix.empty()) return params_.identity_prefix;
  switch (params_.family) {
    case SickFamily::kTim:
      return "TiM";
    case SickFamily::kLms1xx:
      return "LMS1";
    case SickFamily::kLms5xx:
      return "LMS5";
    case SickFamily::kCustom:
      return {};
  }
  return {};
}

void SickDriver::check_identity(const Telegram& t, MonoTimeNs now) {
  const auto id = parse_device_ident(t);
  if (!id) {
    ++counters_.malformed;
    ++counters_.wrong_identity;
    return fault(SickFault::kWrongIdentity, now);
  }
  device_name_size_ = std::min(id->name.size(), device_name_.size());
  std::copy_n(id->name.begin(), device_name_size_, device_name_.begin());
  // A device of another kind (or another maker's device on this port) may parse scans in a way
  // that looks valid but means something else: refuse it before it streams.
  if (!id->name.starts_with(expected_identity())) {
    ++counters_.wrong_identity;
    return fault(SickFault::kWrongIdentity, now);
  }
  enter(params_.query_output_range ? SickState::kQueryRange : SickState::kStartMeasurement, now);
}

bool SickDriver::send_request(SickState s, MonoTimeNs now) {
  Expected<std::size_t, EncodeError> n = Unexpected{EncodeError::kBadValue};
  switch (s) {
    case SickState::kIdentify:
      n = encode_read_device_ident(request_, enc_);
      break;
    case SickState::kLogin:
      n = encode_set_access_mode(request_, enc_);
      break;
    case SickState::kQueryRange:
      n = encode_read_output_range(request_, enc_);
      break;
    case SickState::kStartMeasurement:
      n = encode_start_measurement(request_, enc_);
      break;
    case SickState::kRun:
      n = encode_run(request_, enc_);
      break;
    case SickState::kSubscribe:
      n = encode_scan_subscription(request_, enc_, true);
      break;
    default:
      return true;
  }
  if (!n) {
    fault(SickFault::kSendFailed, now);
    return false;
  }
  // A few dozen bytes into an idle socket: sent whole or the connection is broken.
  const ssize_t sent = ::send(fd_, request_.data(), *n, MSG_DONTWAIT | MSG_NOSIGNAL);
  if (sent != static_cast<ssize_t>(*n)) {
    const int err = sent < 0 ? errno : EAGAIN;
    ++counters_.disconnects;
    fault(SickFault::kSendFailed, now, err);
    return false;
  }
  return true;
}

void SickDriver::enter(SickState s, MonoTimeNs now) {
  state_ = s;
  if (s == SickState::kStreaming) {
    ++counters_.sessions;
    deadline_ns_ = now + seconds_ns(params_.first_scan_timeout_s);
    last_scan_ns_ = now;
    return;
  }
  deadline_ns_ = now + seconds_ns(params_.answer_timeout_s);
  send_request(s, now);
}

AcquireResult SickDriver::acquire(MonoTimeNs now_ns, std::span<ObstaclePoint> out) {
  fault_this_call_ = false;
  fault_in_call_ = false;
  pending_.reset();
  if (state_ == SickState::kIdle && now_ns >= next_attempt_ns_) start_connect(now_ns);
  if (state_ == SickState::kConnecting) {
    pollfd p{fd_, POLLOUT, 0};
    const int r = ::poll(&p, 1, 0);
    if (r > 0) {
      int err = 0;
      socklen_t len = sizeof err;
      if (getsockopt(fd_, SOL_SOCKET, SO_ERROR, &err, &len) != 0) err = errno;
      if (err == 0) {
        finish_connect(now_ns);
      } else {
        ++counters_.connect_failures;
        fault(connect_fault(err), now_ns, err);
      }
    }
  }
  if (fd_ >= 0 && state_ != SickState::kConnecting) read_available(now_ns);
  check_deadlines(now_ns);

  AcquireResult result;
  if (pending_ && !fault_in_call_) {
    // This scan is the newest word on the device: it clears an earlier fault, or names why
    // its data cannot be trusted.
    reported_fault_ = scan_contaminated_ ? SensorFault::kContaminated : plausibility_.fault();
    reported_detail_ = scan_contaminated_ ? status_detail(last_fault_.device_status) : 0;
  }
  result.condition = condition_of(reported_fault_);
  result.fault = reported_fault_;
  result.fault_detail = reported_detail_;
  if (pending_) {
    PreprocessCounters pc;
    const std::size_t n = preprocessor_.run(*pending_, out, pc);
    last_scan_.preprocess = pc;
    result.status = AcquireResult::Status::kBatch;
    result.point_count = static_cast<std::uint32_t>(n);
    result.stamp_ns = pending_->stamp_ns;
    result.received_ns = last_scan_.host_receive_ns;
    result.truncated = pc.dropped_full > 0;
    if (result.truncated) ++counters_.truncated;
    ++counters_.batches;
    pending_.reset();
    return result;
  }
  result.status = fault_this_call_ ? AcquireResult::Status::kFault : AcquireResult::Status::kNoData;
  return result;
}

bool SickDriver::take_buffered(MonoTimeNs now) {
  // Telegrams of the last read still in the framer: all were completed by that read, so they
  // carry its receive stamp. Stops at the first scan (one scan per acquire()); the rest stays.
  framer_may_hold_ = false;
  for (auto p = framer_.next(); !p.empty() && fd_ >= 0; p = framer_.next()) {
    handle_payload(p, framer_rx_ns_, now);
    if (pending_) {
      framer_may_hold_ = fd_ >= 0 && framer_.pending() > 0;
      break;
    }
  }
  if (fd_ >= 0) check_stream_damage(now);
  return pending_.has_value();
}

void SickDriver::read_available(MonoTimeNs now) {
  if (take_buffered(now) || fd_ < 0) return;
  std::size_t budget = static_cast<std::size_t>(std::max(params_.max_read_bytes_per_call, 1024));
  alignas(cmsghdr) char control[CMSG_SPACE(sizeof(timespec))];
  while (fd_ >= 0 && budget > 0) {
    std::span<std::byte> area = framer_.write_area();
    if (area.empty()) {
      // A partial telegram fills the whole buffer: next() drops it as oversize.
      while (!framer_.next().empty()) {
      }
      area = framer_.write_area();
      if (area.empty()) return;
    }
    const std::size_t want = std::min(area.size(), budget);
    iovec iov{area.data(), want};
    msghdr msg{};
    msg.msg_iov = &iov;
    msg.msg_iovlen = 1;
    msg.msg_control = control;
    msg.msg_controllen = sizeof control;
    const ssize_t n = ::recvmsg(fd_, &msg, MSG_DONTWAIT);
    if (n < 0) {
      if (errno == EINTR) continue;
      if (errno == EAGAIN || errno == EWOULDBLOCK) return;
      ++counters_.disconnects;
      fault(SickFault::kSocketError, now, errno);
      return;
    }
    if (n == 0) {
      ++counters_.disconnects;
      fault(SickFault::kConnectionClosed, now);
      return;
    }
    const MonoTimeNs mono = clock_ns(CLOCK_MONOTONIC);
    MonoTimeNs rx_ns = mono;
    for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c != nullptr; c = CMSG_NXTHDR(&msg, c)) {
      if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SCM_TIMESTAMPNS) {
        timespec ts{};
        std::memcpy(&ts, CMSG_DATA(c), sizeof ts);
        const MonoTimeNs real = clock_ns(CLOCK_REALTIME);
        const MonoTimeNs kernel_real =
            static_cast<MonoTimeNs>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
        const MonoTimeNs candidate = mono - (real - kernel_real);
        // Sanity: a realtime step (NTP) must not produce nonsense; then the read time is used.
        if (candidate <= mono && candidate > mono - 2'000'000'000) rx_ns = candidate;
      }
    }
    framer_.commit(static_cast<std::size_t>(n));
    counters_.bytes_received += static_cast<std::uint64_t>(n);
    budget -= static_cast<std::size_t>(n);
    framer_rx_ns_ = rx_ns;
    // Only read again once the framer holds no complete telegram: a scan pending ends the call.
    if (take_buffered(now)) return;
  }
}

void SickDriver::check_stream_damage(MonoTimeNs now) {
  // Telegrams the framer dropped (bad checksum, oversize) count as bad telegrams too, and so
  // does a long run of bytes that are no telegram at all: either makes the driver reconnect.
  const FramerCounters& f = framer_.counters();
  const std::uint64_t dropped = f.bad_checksums + f.oversize;
  if (dropped > framer_dropped_seen_) {
    bad_run_ += static_cast<int>(std::min<std::uint64_t>(dropped - framer_dropped_seen_, 1 << 20));
    framer_dropped_seen_ = dropped;
    if (bad_run_ >= params_.max_bad_telegrams) return fault(SickFault::kGarbage, now);
  }
  if (f.telegrams != telegrams_seen_) {
    telegrams_seen_ = f.telegrams;
    garbage_seen_ = f.garbage_bytes;
  } else if (f.garbage_bytes - garbage_seen_ > 4 * framer_.capacity()) {
    fault(SickFault::kGarbage, now);
  }
}

void SickDriver::bad_telegram(MonoTimeNs now) {
  ++counters_.malformed;
  if (++bad_run_ >= params_.max_bad_telegrams) fault(SickFault::kGarbage, now);
}

void SickDriver::handle_payload(std::span<const std::byte> payload, MonoTimeNs rx_ns,
                                MonoTimeNs now) {
  const auto t = split_telegram(payload, enc_);
  if (!t) {
    bad_telegram(now);
    return;
  }
  if (t->type == CommandType::kSFA) {
    ++counters_.device_errors;
    const auto e = parse_error_answer(*t);
    last_fault_.device_error = e ? *e : DeviceError{SopasError::kUnknownCode, 0};
    fault(SickFault::kDeviceError, now);
    return;
  }
  const auto expect_byte = [&](CommandType type, std::string_view name) -> std::optional<int> {
    const auto v = parse_answer_byte(*t, type, name);
    if (!v) return std::nullopt;
    return *v;
  };
  const auto reject = [&](SickFault f) {
    ++counters_.rejected;
    fault(f, now);
  };
  switch (state_) {
    case SickState::kIdentify:
      if (t->type == CommandType::kSRA && t->name == "DeviceIdent") return check_identity(*t, now);
      break;
    case SickState::kLogin:
      if (const auto v = expect_byte(CommandType::kSAN, "SetAccessMode")) {
        if (*v != 1) return reject(SickFault::kLoginRejected);
        return enter(SickState::kIdentify, now);
      }
      break;
    case SickState::kQueryRange:
      if (t->type == CommandType::kSRA && t->name == "LMPoutputRange") {
        const auto r = parse_output_range(*t);
        if (r) {
          output_range_ = *r;
        } else {
          ++counters_.malformed;
        }
        return enter(SickState::kStartMeasurement, now);
      }
      break;
    case SickState::kStartMeasurement:
      if (const auto v = expect_byte(CommandType::kSAN, "LMCstartmeas")) {
        if (*v != 0) return reject(SickFault::kCommandRejected);
        return enter(SickState::kRun, now);
      }
      break;
    case SickState::kRun:
      if (const auto v = expect_byte(CommandType::kSAN, "Run")) {
        if (*v != 1) return reject(SickFault::kCommandRejected);
        return enter(SickState::kSubscribe, now);
      }
      break;
    case SickState::kSubscribe:
      if (const auto v = expect_byte(CommandType::kSEA, "LMDscandata")) {
        if (*v != 1) return reject(SickFault::kCommandRejected);
        return enter(SickState::kStreaming, now);
      }
      break;
    case SickState::kStreaming:
      if ((t->type == CommandType::kSSN || t->type == CommandType::kSRA) &&
          t->name == "LMDscandata") {
        return handle_scan(*t, rx_ns, now);
      }
      break;
    default:
      break;
  }
  ++counters_.unexpected_telegrams;
}

void SickDriver::handle_scan(const Telegram& t, MonoTimeNs rx_ns, MonoTimeNs now) {
  const auto s = parse_scan_data(t);
  if (!s) return bad_telegram(now);
  ++counters_.scans;
  const ScanHeader& h = s->header;
  const DeviceStatusInfo status = classify_device_status(h.device_status);
  if (status.device_error) {
    // The device says its measurement is wrong: the scan is dropped, the connection kept.
    ++counters_.device_status_errors;
    bad_run_ = 0;
    fault_this_call_ = true;
    fault_in_call_ = true;
    last_fault_.fault = SickFault::kDeviceStatus;
    last_fault_.state = state_;
    last_fault_.at_ns = now;
    last_fault_.device_status = h.device_status;
    reported_fault_ = SensorFault::kDeviceStatus;
    reported_detail_ = status_detail(h.device_status);
    ++counters_.faults;
    last_scan_ns_ = now;  // the device is alive: not a stall
    return;
  }
  if (status.contamination_warning) ++counters_.contamination_warnings;
  if (status.contamination_error) ++counters_.contamination_errors;
  if (status.laser_off) ++counters_.laser_off_scans;
  if (have_scan_counter_ && static_cast<std::uint16_t>(h.scan_counter - last_scan_counter_) != 1) {
    ++counters_.scan_counter_gaps;
  }
  have_scan_counter_ = true;
  last_scan_counter_ = h.scan_counter;

  // Clock: the transmission time is what the receive time observes; beam 0 is mapped with it.
  const ClockSample cs = clock_.update(h.time_of_transmission_us, rx_ns);
  if (cs.warp) ++counters_.clock_resets;
  const MonoTimeNs stamp = clock_.to_host(h.time_since_power_on_us);

  const ScanBuffers buffers{raw_, ranges_, intensities_};
  const auto scan = to_lidar_scan(*s, convention_, stamp, buffers, params_.echo);
  if (!scan && scan.error() == ConvertError::kBufferTooSmall) {
    // Every scan of this device will be too long: a configuration error, named as one.
    ++counters_.too_many_beams;
    return fault(SickFault::kTooManyBeams, now);
  }
  if (!scan) return bad_telegram(now);
  bad_run_ = 0;
  plausibility_.update(count_returns(scan->ranges_m, params_.plausibility.near_field_m));
  scan_contaminated_ = status.contamination_error;
  if (status.contamination_error) last_fault_.device_status = h.device_status;
  if (pending_) ++counters_.dropped_scans;
  pending_ = *scan;
  last_scan_ = SickScanInfo{h.scan_counter,
                            h.telegram_counter,
                            h.time_since_power_on_us,
                            h.time_of_transmission_us,
                            rx_ns,
                            stamp,
                            cs.state,
                            cs.latency_s,
                            static_cast<std::uint32_t>(scan->ranges_m.size()),
                            {}};
  last_scan_ns_ = now;
  if (!session_has_scan_) {
    session_has_scan_ = true;
    backoff_s_ = params_.reconnect_min_s;  // a working session resets the backoff
  }
}

void SickDriver::check_deadlines(MonoTimeNs now) {
  switch (state_) {
    case SickState::kIdle:
      return;
    case SickState::kConnecting:
      if (now > deadline_ns_) {
        ++counters_.timeouts;
        ++counters_.connect_failures;
        fault(SickFault::kConnectTimeout, now, ETIMEDOUT);
      }
      return;
    case SickState::kStreaming: {
      if (!session_has_scan_) {
        if (now > deadline_ns_) {
          ++counters_.stalls;
          fault(SickFault::kNoScans, now);
        }
        return;
      }
      if (now - last_scan_ns_ > seconds_ns(params_.scan_timeout_s)) {
        ++counters_.stalls;
        fault(SickFault::kStall, now);
      }
      return;
    }
    default:
      if (now > deadline_ns_) {
        ++counters_.timeouts;
        const bool mismatch = state_ == SickState::kLogin &&
                              framer_.counters().garbage_bytes > garbage_at_connect_ &&
                              framer_.counters().telegrams == telegrams_at_connect_;
        fault(mismatch ? SickFault::kProtocolMismatch : SickFault::kAnswerTimeout, now);
      }
      return;
  }
}

}  // namespace safetrack::drivers::sick
