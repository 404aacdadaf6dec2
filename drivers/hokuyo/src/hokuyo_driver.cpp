#include "safetrack/drivers/hokuyo/hokuyo_driver.hpp"

#include <algorithm>
#include <cmath>

#include "safetrack/drivers/hokuyo/reply_framer.hpp"
#include "safetrack/drivers/hokuyo/scan_clock.hpp"
#include "tcp_client.hpp"

namespace safetrack::drivers::hokuyo {

std::string_view to_string(HokuyoConfigError e) {
  switch (e) {
    case HokuyoConfigError::kBadHost:
      return "host is not a numeric IPv4 address";
    case HokuyoConfigError::kBadPort:
      return "port outside 1..65535";
    case HokuyoConfigError::kBadCluster:
      return "cluster outside 1..99";
    case HokuyoConfigError::kBadSkip:
      return "skip outside 0..9";
    case HokuyoConfigError::kBadTimeout:
      return "a timeout or backoff is not positive";
    case HokuyoConfigError::kBadReadLimit:
      return "max_read_bytes below 1024";
  }
  return "?";
}

std::string_view to_string(HokuyoFault f) {
  switch (f) {
    case HokuyoFault::kNone:
      return "none";
    case HokuyoFault::kConfigError:
      return "invalid configuration";
    case HokuyoFault::kConnectRefused:
      return "connection refused (nothing listening on the port)";
    case HokuyoFault::kConnectTimeout:
      return "connect timed out (address, cable or firewall)";
    case HokuyoFault::kConnectFailed:
      return "connect failed (network unreachable)";
    case HokuyoFault::kPeerClosed:
      return "device closed the connection";
    case HokuyoFault::kReadError:
      return "read error (connection reset)";
    case HokuyoFault::kWriteError:
      return "write error";
    case HokuyoFault::kReplyTimeout:
      return "connected, but a start-up command got no answer";
    case HokuyoFault::kMalformedReply:
      return "malformed start-up reply";
    case HokuyoFault::kBadParameters:
      return "unusable PP parameters";
    case HokuyoFault::kDeviceError:
      return "device answered with an error status";
    case HokuyoFault::kStreamStall:
      return "streaming stalled (no scan in time)";
    case HokuyoFault::kWrongIdentity:
      return "VV vendor or PP model is not the configured device";
  }
  return "?";
}

std::string_view to_string(HokuyoState s) {
  switch (s) {
    case HokuyoState::kConfigError:
      return "config_error";
    case HokuyoState::kBackoff:
      return "backoff";
    case HokuyoState::kConnecting:
      return "connecting";
    case HokuyoState::kStopping:
      return "QT";
    case HokuyoState::kVersion:
      return "VV";
    case HokuyoState::kParameters:
      return "PP";
    case HokuyoState::kState:
      return "II";
    case HokuyoState::kTimeAdjustEnter:
      return "TM0";
    case HokuyoState::kTimeAdjustRead:
      return "TM1";
    case HokuyoState::kTimeAdjustLeave:
      return "TM2";
    case HokuyoState::kLaserOn:
      return "BM";
    case HokuyoState::kStartStream:
      return "MD/ME";
    case HokuyoState::kStreaming:
      return "streaming";
  }
  return "?";
}

std::size_t HokuyoParams::max_points_per_batch() const {
  const int c = std::clamp(cluster, 1, 99);
  return value_count(0, 1080, static_cast<std::uint8_t>(c));
}

Status<HokuyoConfigError> validate(const HokuyoParams& p) {
  sockaddr_in addr{};
  if (!detail::parse_ipv4(p.host, static_cast<std::uint16_t>(p.port), addr)) {
    return Unexpected{HokuyoConfigError::kBadHost};
  }
  if (p.port < 1 || p.port > 65535) return Unexpected{HokuyoConfigError::kBadPort};
  if (p.cluster < 1 || p.cluster > 99) return Unexpected{HokuyoConfigError::kBadCluster};
  if (p.skip < 0 || p.skip > 9) return Unexpected{HokuyoConfigError::kBadSkip};
  if (!(p.connect_timeout_s > 0.0) || !(p.reply_timeout_s > 0.0) || !(p.stall_timeout_s > 0.0) ||
      !(p.backoff_initial_s >= 0.0) || !(p.backoff_max_s >= p.backoff_initial_s) ||
      p.time_adjust_samples < 1) {
    return Unexpected{HokuyoConfigError::kBadTimeout};
  }
  if (p.max_read_bytes < 1024) return Unexpected{HokuyoConfigError::kBadReadLimit};
  return {};
}

namespace {

constexpr MonoTimeNs seconds_to_ns(double s) {
  return static_cast<MonoTimeNs>(s * 1e9);
}

bool is_socket_fault(HokuyoFault f) {
  return f == HokuyoFault::kPeerClosed || f == HokuyoFault::kReadError ||
         f == HokuyoFault::kWriteError || f == HokuyoFault::kConnectRefused ||
         f == HokuyoFault::kConnectTimeout || f == HokuyoFault::kConnectFailed;
}

HokuyoFault connect_fault(detail::TcpError e) {
  switch (e) {
    case detail::TcpError::kRefused:
      return HokuyoFault::kConnectRefused;
    case detail::TcpError::kUnreachable:
      return HokuyoFault::kConnectFailed;
    default:
      return HokuyoFault::kConnectFailed;
  }
}

/// Where the start-up parse error of a typed reply belongs.
HokuyoFault startup_parse_fault(ParseError e) {
  switch (e) {
    case ParseError::kMissingKey:
    case ParseError::kBadNumber:
    case ParseError::kInconsistentParams:
      return HokuyoFault::kBadParameters;
    case ParseError::kErrorStatus:
      return HokuyoFault::kDeviceError;
    default:
      return HokuyoFault::kMalformedReply;
  }
}

/// The cause every SensorDriver reports, for each way this driver fails; `status` is the error
/// status of a kDeviceError.
SensorFault sensor_fault_of(HokuyoFault f, const DeviceStatus& status) {
  switch (f) {
    case HokuyoFault::kNone:
      return SensorFault::kNone;
    case HokuyoFault::kConfigError:
      return SensorFault::kConfigError;
    case HokuyoFault::kConnectRefused:
      return SensorFault::kConnectionRefused;
    case HokuyoFault::kConnectTimeout:
    case HokuyoFault::kReplyTimeout:
      return SensorFault::kTimeout;
    case HokuyoFault::kConnectFailed:
      return SensorFault::kConnectFailed;
    case HokuyoFault::kPeerClosed:
    case HokuyoFault::kReadError:
    case HokuyoFault::kWriteError:
      return SensorFault::kConnectionLost;
    case HokuyoFault::kMalformedReply:
      return SensorFault::kProtocolError;
    case HokuyoFault::kBadParameters:
      return SensorFault::kBadDeviceParameters;
    case HokuyoFault::kDeviceError:
      // A hardware fault (50-97, BM 01) or a stopped measurement is the device's own state; any
      // other code is a refused command.
      return status.kind == StatusKind::kHardwareFault || status.kind == StatusKind::kStopped
                 ? SensorFault::kDeviceStatus
                 : SensorFault::kDeviceError;
    case HokuyoFault::kStreamStall:
      return SensorFault::kNoData;
    case HokuyoFault::kWrongIdentity:
      return SensorFault::kWrongIdentity;
  }
  return SensorFault::kDeviceError;  // unknown: never "none"
}

bool same_scan(const ScanRequest& a, const ScanRequest& b) {
  return a.command == b.command && a.start_step == b.start_step && a.end_step == b.end_step &&
         a.cluster == b.cluster && a.skip == b.skip;
}

}  // namespace

struct HokuyoDriver::Impl {
  struct RawScan {
    std::array<std::uint32_t, kMaxSteps> ranges{};
    std::array<std::uint32_t, kMaxSteps> intensities{};
    ScanReply reply;  ///< its spans view the arrays above
    ScanClock::Stamp stamp;
    MonoTimeNs received_ns{0};
  };

  Impl(const HokuyoParams& p, const SensorMount& mount)
      : params(p),
        preprocessor(p.preprocess, mount),
        plausibility(p.plausibility),
        clock(make_clock_params(p)) {}

  static ScanClock::Params make_clock_params(const HokuyoParams& p) {
    ScanClock::Params c;
    c.estimator = p.clock;
    return c;
  }

  // --- configuration
  HokuyoParams params;
  sockaddr_in addr{};
  LidarPreprocessor preprocessor;
  PlausibilityMonitor plausibility;

  // --- connection
  detail::TcpClient tcp;
  ReplyFramer framer;
  ScanClock clock;
  TimeAdjustSeed seed;
  HokuyoState state{HokuyoState::kBackoff};
  MonoTimeNs deadline_ns{0};
  MonoTimeNs next_attempt_ns{0};
  int failed_attempts{0};
  bool ever_connected{false};
  bool attempted{false};
  CommandBytes tx;
  std::size_t tx_sent{0};
  MonoTimeNs tm_sent_ns{0};
  int tm_left{0};
  ScanRequest request;
  CommandBytes scan_command;
  MonoTimeNs stall_ns{0};
  MonoTimeNs last_scan_call_ns{0};

  // --- device
  SensorParameters pp;
  VersionInfo vv;
  SensorState ii;
  DeviceStatus last_status;
  FixedText<4> last_status_command;

  // --- scans
  std::array<RawScan, 2> raw;
  int newest{0};
  bool have_new{false};
  MonoTimeNs framer_received_ns{0};  ///< receive stamp of the read that filled the framer last
  bool framer_may_hold{false};       ///< complete replies may follow the scan being delivered
  std::array<float, kMaxSteps> ranges_m{};
  std::array<float, kMaxSteps> intensities{};
  HokuyoScanInfo info;

  // --- results
  HokuyoCounters hc;
  DriverCounters dc;
  HokuyoFault last_fault{HokuyoFault::kNone};
  HokuyoState last_fault_state{HokuyoState::kBackoff};
  bool fault_this_call{false};
  // The condition reported with each result: the last fault until a scan clears it.
  SensorFault reported_fault{SensorFault::kNone};
  std::uint32_t reported_detail{0};

  AcquireResult acquire(MonoTimeNs now, std::span<ObstaclePoint> out);
  void begin_connect(MonoTimeNs now);
  void on_connected(MonoTimeNs now);
  void send(const CommandBytes& c, HokuyoState next, MonoTimeNs now);
  void send(SimpleCommand c, HokuyoState next, MonoTimeNs now);
  bool flush();
  void read(MonoTimeNs now);
  /// Handles complete replies up to the first scan. @return a scan waits to be delivered.
  bool drain(MonoTimeNs now, MonoTimeNs received_ns);
  bool scan_ready() const { return have_new && state == HokuyoState::kStreaming; }
  void handle(std::span<const std::byte> reply, MonoTimeNs now, MonoTimeNs received_ns);
  void handle_scan(std::span<const std::byte> reply, MonoTimeNs now, MonoTimeNs received_ns);
  void start_laser(MonoTimeNs now);
  void check_deadlines(MonoTimeNs now);
  void device_error(const ReplyHeader& h, MonoTimeNs now);
  void malformed(ParseError e);
  void fault(HokuyoFault f, MonoTimeNs now);
  AcquireResult deliver(std::span<ObstaclePoint> out);
  void send_quit_best_effort();
};

void HokuyoDriver::Impl::begin_connect(MonoTimeNs now) {
  ++hc.connect_attempts;
  if (attempted) ++dc.reconnects;
  attempted = true;
  const Status<detail::TcpError> s = tcp.start_connect(addr);
  if (!s) {
    fault(connect_fault(s.error()), now);
    return;
  }
  state = HokuyoState::kConnecting;
  deadline_ns = now + seconds_to_ns(params.connect_timeout_s);
}

void HokuyoDriver::Impl::on_connected(MonoTimeNs now) {
  ++hc.connections;
  ever_connected = true;
  framer.reset();
  framer_may_hold = false;
  clock.reset();
  seed.clear();
  have_new = false;
  // QT first: a device left streaming by an earlier client stops, and its answer proves the
  // device speaks SCIP 2.0 before anything else is asked.
  send(SimpleCommand::kLaserOff, HokuyoState::kStopping, now);
}

void HokuyoDriver::Impl::send(const CommandBytes& c, HokuyoState next, MonoTimeNs now) {
  tx = c;
  tx_sent = 0;
  state = next;
  deadline_ns = now + seconds_to_ns(params.reply_timeout_s);
  if (next == HokuyoState::kTimeAdjustRead) tm_sent_ns = detail::monotonic_now_ns();
  if (!flush()) fault(HokuyoFault::kWriteError, now);
}

void HokuyoDriver::Impl::send(SimpleCommand c, HokuyoState next, MonoTimeNs now) {
  const Expected<CommandBytes, CommandError> bytes = encode_command(c);
  send(*bytes, next, now);  // commands without a tag always encode
}

bool HokuyoDriver::Impl::flush() {
  while (tx_sent < tx.size) {
    const Expected<std::size_t, detail::TcpError> n = tcp.send(tx.as_bytes().subspan(tx_sent));
    if (!n) return false;
    if (*n == 0) return true;  // socket buffer full: the rest goes next call
    tx_sent += *n;
  }
  return true;
}

void HokuyoDriver::Impl::fault(HokuyoFault f, MonoTimeNs now) {
  ++hc.faults[static_cast<std::size_t>(f)];
  ++dc.faults;
  last_fault = f;
  last_fault_state = state;
  fault_this_call = true;
  reported_fault = sensor_fault_of(f, last_status);
  reported_detail = f == HokuyoFault::kDeviceError
                        ? (std::uint32_t{static_cast<unsigned char>(last_status.code[0])} << 8) |
                              static_cast<unsigned char>(last_status.code[1])
                        : 0;
  if (!is_socket_fault(f)) send_quit_best_effort();
  tcp.close();
  framer.reset();
  framer_may_hold = false;
  have_new = false;
  const double delay_s =
      std::min(params.backoff_max_s,
               params.backoff_initial_s * std::ldexp(1.0, std::min(failed_attempts, 30)));
  ++failed_attempts;
  next_attempt_ns = now + seconds_to_ns(delay_s);
  state = HokuyoState::kBackoff;
}

void HokuyoDriver::Impl::send_quit_best_effort() {
  if (!tcp.is_open() || state == HokuyoState::kConnecting) return;
  const Expected<CommandBytes, CommandError> qt = encode_command(SimpleCommand::kLaserOff);
  (void)tcp.send(qt->as_bytes());
}

void HokuyoDriver::Impl::malformed(ParseError e) {
  ++hc.malformed_replies;
  if (e == ParseError::kBadChecksum) ++hc.checksum_errors;
}

void HokuyoDriver::Impl::device_error(const ReplyHeader& h, MonoTimeNs now) {
  ++hc.device_errors;
  last_status = h.status;
  last_status_command.assign(h.command);
  fault(HokuyoFault::kDeviceError, now);
}

void HokuyoDriver::Impl::read(MonoTimeNs now) {
  // Replies of the last read still framed first: one scan per acquire(), in order.
  if (drain(now, framer_received_ns)) return;
  std::size_t budget = static_cast<std::size_t>(params.max_read_bytes);
  while (budget > 0 && tcp.is_open()) {
    std::span<std::byte> area = framer.write_area();
    if (area.empty()) break;  // cannot happen: reads only follow a drain() that took all
    area = area.first(std::min(area.size(), budget));
    const Expected<detail::TcpClient::Received, detail::TcpError> r = tcp.receive(area);
    if (!r) {
      fault(r.error() == detail::TcpError::kClosed ? HokuyoFault::kPeerClosed
                                                   : HokuyoFault::kReadError,
            now);
      return;
    }
    if (r->bytes == 0) return;
    framer.commit(r->bytes);
    budget -= r->bytes;
    hc.bytes_received += r->bytes;
    framer_received_ns = r->kernel_ns != 0 ? r->kernel_ns : detail::monotonic_now_ns();
    // Every reply this read completed carries its stamp; the socket is read again only once
    // the framer holds no complete reply.
    if (drain(now, framer_received_ns)) return;
  }
}

bool HokuyoDriver::Impl::drain(MonoTimeNs now, MonoTimeNs received_ns) {
  framer_may_hold = false;
  while (tcp.is_open() && !scan_ready()) {
    const std::optional<std::span<const std::byte>> reply = framer.next();
    if (!reply) break;
    ++hc.replies;
    handle(*reply, now, received_ns);
  }
  hc.framer_overflows = framer.counters().overflows;
  const bool ready = scan_ready();
  framer_may_hold = ready && tcp.is_open() && framer.buffered() > 0;
  return ready;
}

void HokuyoDriver::Impl::start_laser(MonoTimeNs now) {
  send(SimpleCommand::kLaserOn, HokuyoState::kLaserOn, now);
}

void HokuyoDriver::Impl::handle(std::span<const std::byte> reply, MonoTimeNs now,
                                MonoTimeNs received_ns) {
  const Expected<ReplyHeader, ParseError> h = parse_reply_header(reply);
  if (!h) {
    malformed(h.error());
    return;
  }
  if (state == HokuyoState::kStreaming || state == HokuyoState::kStartStream) {
    handle_scan(reply, now, received_ns);
    return;
  }
  // Start-up: a reply to another command (e.g. a scan still in flight before QT) is skipped.
  std::string_view expected;
  switch (state) {
    case HokuyoState::kStopping:
      expected = "QT";
      break;
    case HokuyoState::kVersion:
      expected = "VV";
      break;
    case HokuyoState::kParameters:
      expected = "PP";
      break;
    case HokuyoState::kState:
      expected = "II";
      break;
    case HokuyoState::kTimeAdjustEnter:
      expected = "TM0";
      break;
    case HokuyoState::kTimeAdjustRead:
      expected = "TM1";
      break;
    case HokuyoState::kTimeAdjustLeave:
      expected = "TM2";
      break;
    case HokuyoState::kLaserOn:
      expected = "BM";
      break;
    default:
      return;
  }
  const std::string_view echo = h->echo.substr(0, h->echo.find(';'));
  if (echo != expected) {
    ++hc.unexpected_replies;
    return;
  }
  const bool time_adjust = state == HokuyoState::kTimeAdjustEnter ||
                           state == HokuyoState::kTimeAdjustRead ||
                           state == HokuyoState::kTimeAdjustLeave;
  if (!h->status.ok()) {
    if (!time_adjust) {
      device_error(*h, now);
      return;
    }
    // TM is optional: a device that refuses it streams with the modelled latency.
    ++hc.device_errors;
    last_status = h->status;
    last_status_command.assign(h->command);
    if (state == HokuyoState::kTimeAdjustEnter) {
      start_laser(now);
    } else {
      send(SimpleCommand::kTimeAdjustLeave, HokuyoState::kTimeAdjustLeave, now);
    }
    return;
  }

  switch (state) {
    case HokuyoState::kStopping:
      send(SimpleCommand::kVersion, HokuyoState::kVersion, now);
      return;
    case HokuyoState::kVersion: {
      const Expected<VersionInfo, ParseError> v = parse_version_reply(reply);
      if (!v) {
        malformed(v.error());
        fault(startup_parse_fault(v.error()), now);
        return;
      }
      vv = *v;
      // Another maker's device (or a SICK on the wrong port answering in kind) is refused
      // before its data is read as Hokuyo ranges.
      if (vv.vendor.view().find(params.expected_vendor) == std::string_view::npos) {
        fault(HokuyoFault::kWrongIdentity, now);
        return;
      }
      send(SimpleCommand::kParameters, HokuyoState::kParameters, now);
      return;
    }
    case HokuyoState::kParameters: {
      const Expected<SensorParameters, ParseError> p = parse_parameters_reply(reply);
      if (!p) {
        if (startup_parse_fault(p.error()) == HokuyoFault::kMalformedReply) malformed(p.error());
        fault(startup_parse_fault(p.error()), now);
        return;
      }
      pp = *p;
      if (!pp.model.view().starts_with(params.expected_model)) {
        fault(HokuyoFault::kWrongIdentity, now);
        return;
      }
      request.command = params.intensities ? ScanCommand::kME : ScanCommand::kMD;
      request.start_step = static_cast<std::uint16_t>(pp.amin);
      request.end_step = static_cast<std::uint16_t>(pp.amax);
      request.cluster = static_cast<std::uint8_t>(params.cluster);
      request.skip = static_cast<std::uint8_t>(params.skip);
      request.scan_count = 0;
      scan_command = *encode_command(request);  // valid: PP and params are checked
      const double sweep_s =
          static_cast<double>(request.end_step - request.start_step) * pp.step_time_s();
      clock.set_model_latency(seconds_to_ns(sweep_s + params.latency_floor_s));
      const double period_s = pp.scan_period_s() * static_cast<double>(params.skip + 1);
      stall_ns = seconds_to_ns(std::max(params.stall_timeout_s, 4.0 * period_s));
      send(SimpleCommand::kState, HokuyoState::kState, now);
      return;
    }
    case HokuyoState::kState: {
      const Expected<SensorState, ParseError> s = parse_state_reply(reply);
      if (!s) {
        malformed(s.error());
        fault(startup_parse_fault(s.error()), now);
        return;
      }
      ii = *s;
      if (params.time_adjust) {
        send(SimpleCommand::kTimeAdjustEnter, HokuyoState::kTimeAdjustEnter, now);
      } else {
        start_laser(now);
      }
      return;
    }
    case HokuyoState::kTimeAdjustEnter:
      tm_left = params.time_adjust_samples;
      send(SimpleCommand::kTimeAdjustRead, HokuyoState::kTimeAdjustRead, now);
      return;
    case HokuyoState::kTimeAdjustRead: {
      const Expected<std::uint32_t, ParseError> t = parse_time_reply(reply);
      if (t) {
        seed.add(tm_sent_ns, received_ns, *t);
      } else {
        malformed(t.error());
      }
      if (--tm_left > 0) {
        send(SimpleCommand::kTimeAdjustRead, HokuyoState::kTimeAdjustRead, now);
      } else {
        send(SimpleCommand::kTimeAdjustLeave, HokuyoState::kTimeAdjustLeave, now);
      }
      return;
    }
    case HokuyoState::kTimeAdjustLeave:
      (void)clock.seed(seed);
      start_laser(now);
      return;
    case HokuyoState::kLaserOn:
      send(scan_command, HokuyoState::kStartStream, now);
      return;
    default:
      return;
  }
}

void HokuyoDriver::Impl::handle_scan(std::span<const std::byte> reply, MonoTimeNs now,
                                     MonoTimeNs received_ns) {
  RawScan& spare = raw[static_cast<std::size_t>(1 - newest)];
  const Expected<ScanReply, ParseError> s =
      parse_scan_reply(reply, spare.ranges, spare.intensities);
  if (!s) {
    if (s.error() == ParseError::kUnexpectedCommand) {
      ++hc.unexpected_replies;
    } else {
      malformed(s.error());
    }
    return;
  }
  if (!same_scan(s->echo.request, request)) {
    ++hc.unexpected_replies;
    return;
  }
  if (!s->status.ok()) {
    ReplyHeader h;
    h.status = s->status;
    h.command = command_text(s->echo.request.command);
    device_error(h, now);
    return;
  }
  if (state == HokuyoState::kStartStream) {
    state = HokuyoState::kStreaming;
    ++hc.streams_started;
    last_scan_call_ns = now;
  }
  if (!s->has_data) return;  // the answer to MD/ME itself (00), or 98 "resumed"

  spare.reply = *s;
  spare.received_ns = received_ns;
  spare.stamp = clock.on_scan(s->timestamp_ms, received_ns);
  if (spare.stamp.warp) ++hc.clock_warps;
  newest = 1 - newest;
  if (have_new) ++hc.scans_superseded;  // not while streaming: drain() stops at each scan
  have_new = true;
  ++hc.scans;
  last_scan_call_ns = now;
  failed_attempts = 0;  // a working stream resets the backoff
}

void HokuyoDriver::Impl::check_deadlines(MonoTimeNs now) {
  switch (state) {
    case HokuyoState::kConfigError:
    case HokuyoState::kBackoff:
      return;
    case HokuyoState::kConnecting:
      if (now > deadline_ns) fault(HokuyoFault::kConnectTimeout, now);
      return;
    case HokuyoState::kStreaming:
      if (now - last_scan_call_ns > stall_ns) fault(HokuyoFault::kStreamStall, now);
      return;
    default:
      if (now > deadline_ns) fault(HokuyoFault::kReplyTimeout, now);
      return;
  }
}

AcquireResult HokuyoDriver::Impl::deliver(std::span<ObstaclePoint> out) {
  RawScan& s = raw[static_cast<std::size_t>(newest)];
  have_new = false;
  ConversionCounters conv;
  const LidarScan scan =
      to_lidar_scan(s.reply, pp, s.stamp.first_beam_ns, ranges_m, intensities, conv);
  PreprocessCounters pc;
  const std::size_t n = preprocessor.run(scan, out, pc);
  // Plausibility per delivered scan: superseded scans within one call are not judged, which
  // only delays a verdict by the scans the sensor thread missed.
  reported_fault =
      plausibility.update(count_returns(scan.ranges_m, params.plausibility.near_field_m));
  reported_detail = 0;

  info.device_stamp_ms = s.reply.timestamp_ms;
  info.stamp_ns = s.stamp.first_beam_ns;
  info.received_ns = s.received_ns;
  info.clock_state = s.stamp.state;
  info.clock_seeded = s.stamp.seeded;
  info.values = static_cast<std::uint32_t>(s.reply.ranges_mm.size());
  info.conversion = conv;
  info.preprocess = pc;

  AcquireResult r;
  r.status = AcquireResult::Status::kBatch;
  r.point_count = static_cast<std::uint32_t>(n);
  r.stamp_ns = s.stamp.first_beam_ns;
  r.received_ns = s.received_ns;
  r.truncated = pc.dropped_full > 0;
  r.condition = condition_of(reported_fault);
  r.fault = reported_fault;
  r.fault_detail = reported_detail;
  ++dc.batches;
  if (r.truncated) ++dc.truncated;
  return r;
}

AcquireResult HokuyoDriver::Impl::acquire(MonoTimeNs now, std::span<ObstaclePoint> out) {
  fault_this_call = false;
  const auto report = [this](AcquireResult r) {
    r.condition = condition_of(reported_fault);
    r.fault = reported_fault;
    r.fault_detail = reported_detail;
    return r;
  };
  if (state == HokuyoState::kConfigError) {
    AcquireResult r;
    r.status = AcquireResult::Status::kFault;
    return report(r);
  }
  if (state == HokuyoState::kBackoff) {
    if (now < next_attempt_ns) return report(AcquireResult{});
    begin_connect(now);
  }
  if (state == HokuyoState::kConnecting) {
    const Expected<detail::TcpClient::Progress, detail::TcpError> p = tcp.poll_connect();
    if (!p) {
      fault(connect_fault(p.error()), now);
    } else if (*p == detail::TcpClient::Progress::kConnected) {
      on_connected(now);
    }
  }
  if (state != HokuyoState::kBackoff && state != HokuyoState::kConnecting) {
    if (tx_sent < tx.size && !flush()) fault(HokuyoFault::kWriteError, now);
    if (tcp.is_open()) read(now);
  }
  check_deadlines(now);

  if (have_new && state == HokuyoState::kStreaming) return deliver(out);
  AcquireResult r;
  if (fault_this_call) r.status = AcquireResult::Status::kFault;
  return report(r);
}

HokuyoDriver::HokuyoDriver(const HokuyoParams& params, const SensorMount& mount)
    : impl_(std::make_unique<Impl>(params, mount)) {
  Impl& d = *impl_;
  if (!validate(params) ||
      !detail::parse_ipv4(params.host, static_cast<std::uint16_t>(params.port), d.addr)) {
    d.state = HokuyoState::kConfigError;
    d.last_fault = HokuyoFault::kConfigError;
    d.last_fault_state = HokuyoState::kConfigError;
    d.reported_fault = SensorFault::kConfigError;
    ++d.hc.faults[static_cast<std::size_t>(HokuyoFault::kConfigError)];
    ++d.dc.faults;
  }
}

HokuyoDriver::~HokuyoDriver() {
  impl_->send_quit_best_effort();
  impl_->tcp.close();
}

AcquireResult HokuyoDriver::acquire(MonoTimeNs now_ns, std::span<ObstaclePoint> out) {
  return impl_->acquire(now_ns, out);
}

DriverCounters HokuyoDriver::counters() const {
  DriverCounters c = impl_->dc;
  c.malformed = impl_->hc.malformed_replies;
  c.telegrams = impl_->hc.scans;
  c.dropped_superseded = impl_->hc.scans_superseded;
  return c;
}

int HokuyoDriver::wait_fd() const {
  const HokuyoState s = impl_->state;
  return s == HokuyoState::kConnecting || s == HokuyoState::kBackoff ? -1 : impl_->tcp.fd();
}
bool HokuyoDriver::has_buffered_scan() const {
  return impl_->framer_may_hold;
}

const HokuyoCounters& HokuyoDriver::hokuyo_counters() const {
  return impl_->hc;
}
HokuyoState HokuyoDriver::state() const {
  return impl_->state;
}
HokuyoFault HokuyoDriver::last_fault() const {
  return impl_->last_fault;
}
HokuyoState HokuyoDriver::last_fault_state() const {
  return impl_->last_fault_state;
}
SensorFault HokuyoDriver::sensor_fault() const {
  return impl_->reported_fault;
}
DeviceStatus HokuyoDriver::last_device_status() const {
  return impl_->last_status;
}
std::string_view HokuyoDriver::last_device_status_command() const {
  return impl_->last_status_command.view();
}
const SensorParameters& HokuyoDriver::sensor_parameters() const {
  return impl_->pp;
}
const VersionInfo& HokuyoDriver::version() const {
  return impl_->vv;
}
const SensorState& HokuyoDriver::sensor_state() const {
  return impl_->ii;
}
const HokuyoScanInfo& HokuyoDriver::last_scan() const {
  return impl_->info;
}
ClockStatus HokuyoDriver::clock_status() const {
  return impl_->clock.status();
}
MonoTimeNs HokuyoDriver::clock_seed_width_ns() const {
  return impl_->clock.seeded() ? impl_->seed.width_ns() : 0;
}
MonoTimeNs HokuyoDriver::clock_latency_ns() const {
  return impl_->clock.latency_ns();
}

}  // namespace safetrack::drivers::hokuyo
