#include "sick_emulator.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <ctime>
#include <deque>
#include <optional>
#include <random>
#include <thread>

#include "safetrack/drivers/sick/scan_data.hpp"
#include "safetrack/drivers/sim/sim_lidar.hpp"
#include "safetrack/drivers/sim/sim_world.hpp"

namespace safetrack::tools {

namespace sick = drivers::sick;
using sick::CommandType;
using sick::Encoding;

namespace {

MonoTimeNs mono_now() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<MonoTimeNs>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

constexpr std::size_t kTruthCapacity = 100000;

}  // namespace

struct SickEmulator::Impl {
  SickEmulatorOptions opt;
  sim::SimWorld world;
  std::unique_ptr<sim::SimLidar> lidar;
  int listen_fd{-1};
  int client_fd{-1};
  MonoTimeNs t0{0};

  // Session state
  bool logged_in{false};
  bool subscribed{false};
  bool stalled{false};
  MonoTimeNs stream_start{0};
  MonoTimeNs next_scan{0};
  std::uint64_t session_scans{0};
  int disconnects_done{0};
  bool stall_done{false};
  std::optional<sick::Framer> framer;
  std::deque<std::byte> out_queue;

  // Scan production
  std::uint16_t counter{0};
  std::uint64_t scans_total{0};
  std::vector<float> ranges;
  std::vector<std::uint16_t> dist, dist2, rssi;
  std::vector<std::byte> frame;
  std::mt19937_64 rng;
  std::int32_t start_1e4{0};
  std::uint16_t step_1e4{0};

  mutable std::mutex mutex;  // guards stats, truth and sent
  SickEmulatorStats stats;
  std::deque<SickTruth> truth;

  // Step mode
  std::atomic<bool> obstacle{false};
  bool prepared_obstacle{false};
  std::uint64_t bytes_queued{0};  ///< bytes ever put in out_queue (this session and before)
  std::uint64_t bytes_sent{0};    ///< bytes ever written
  struct PendingTelegram {
    std::uint64_t end_offset;  ///< bytes_queued after its last byte
    std::uint64_t sequence;
  };
  std::deque<PendingTelegram> pending;  // telegrams not yet completely written
  std::deque<SickSentTelegram> sent;
  std::uint64_t next_sequence{0};

  explicit Impl(sim::SimWorld w) : world(std::move(w)) {}

  std::uint32_t device_us(MonoTimeNs host_ns) const {
    const double us = 1e-3 * static_cast<double>(host_ns - t0) * (1.0 + opt.clock_drift_ppm * 1e-6);
    return static_cast<std::uint32_t>(
        (static_cast<std::uint64_t>(opt.clock_start_us) + static_cast<std::uint64_t>(us)) &
        0xFFFFFFFFULL);
  }

  void close_client() {
    if (client_fd >= 0) ::close(client_fd);
    client_fd = -1;
    logged_in = subscribed = stalled = false;
    prepared = false;
    bytes_sent += out_queue.size();  // dropped: their telegrams never complete
    out_queue.clear();
    pending.clear();
    if (framer) framer->reset();
  }

  /// Stamps the telegrams whose last byte has now been written.
  void stamp_written() {
    if (pending.empty()) return;
    const MonoTimeNs now = mono_now();
    std::lock_guard lock(mutex);
    while (!pending.empty() && pending.front().end_offset <= bytes_sent) {
      const std::uint64_t seq = pending.front().sequence;
      pending.pop_front();
      ++stats.scans_written;
      if (!sent.empty() && seq >= sent.front().sequence) {
        sent[static_cast<std::size_t>(seq - sent.front().sequence)].last_byte_ns = now;
      }
    }
  }

  bool flush() {
    while (!out_queue.empty() && client_fd >= 0) {
      std::byte chunk[16384];
      const std::size_t n = std::min(out_queue.size(), sizeof chunk);
      std::copy_n(out_queue.begin(), n, chunk);
      const ssize_t written = ::send(client_fd, chunk, n, MSG_DONTWAIT | MSG_NOSIGNAL);
      if (written < 0) {
        if (errno == EAGAIN || errno == EWOULDBLOCK) return true;
        close_client();
        return false;
      }
      out_queue.erase(out_queue.begin(), out_queue.begin() + written);
      bytes_sent += static_cast<std::uint64_t>(written);
      stamp_written();
    }
    if (out_queue.size() > (8U << 20)) close_client();  // a client that does not read
    return client_fd >= 0;
  }

  void send_bytes(std::span<const std::byte> bytes, bool allow_split) {
    if (client_fd < 0) return;
    if (allow_split && opt.split_writes && out_queue.empty() && bytes.size() >= 3) {
      // Three pieces, each its own segment (TCP_NODELAY), a little apart.
      const std::size_t cut1 = bytes.size() / 3, cut2 = 2 * bytes.size() / 3 + 1;
      const std::size_t cuts[4] = {0, cut1, std::min(cut2, bytes.size()), bytes.size()};
      for (int k = 0; k < 3; ++k) {
        out_queue.insert(out_queue.end(), bytes.begin() + cuts[k], bytes.begin() + cuts[k + 1]);
        bytes_queued += cuts[k + 1] - cuts[k];
        if (!flush()) return;
        if (k < 2) std::this_thread::sleep_for(std::chrono::microseconds(300));
      }
      return;
    }
    out_queue.insert(out_queue.end(), bytes.begin(), bytes.end());
    bytes_queued += bytes.size();
    flush();
  }

  template <typename F>
  void reply(F&& build) {
    std::array<std::byte, 256> buf{};
    sick::TelegramWriter w(buf, opt.encoding);
    build(w);
    const auto n = w.finish();
    if (n) send_bytes(std::span<const std::byte>(buf.data(), *n), true);
  }

  void error_answer(std::uint16_t code) {
    {
      std::lock_guard lock(mutex);
      ++stats.error_answers;
    }
    reply([&](sick::TelegramWriter& w) {
      w.command("sFA");
      if (opt.encoding == Encoding::kColaB) {
        w.u16(code);
      } else {
        w.u16(code);
      }
    });
  }

  void handle_request(std::span<const std::byte> payload, MonoTimeNs now) {
    {
      std::lock_guard lock(mutex);
      ++stats.requests;
    }
    const auto t = sick::split_telegram(payload, opt.encoding);
    if (!t) return error_answer(static_cast<std::uint16_t>(sick::SopasError::kUnknownColaCommand));
    const std::string_view name = t->name;
    if (t->type == CommandType::kSMN && name == "SetAccessMode") {
      if (opt.wrong_answers) {
        return error_answer(static_cast<std::uint16_t>(sick::SopasError::kMethodAccessDenied));
      }
      logged_in = !opt.reject_login;
      return reply([&](auto& w) { w.command("sAN SetAccessMode").u8(logged_in ? 1 : 0); });
    }
    if (t->type == CommandType::kSRN && name == "LMPoutputRange") {
      return reply([&](auto& w) {
        w.command("sRA LMPoutputRange").u16(1).u32(step_1e4).i32(start_1e4);
        w.i32(start_1e4 + step_1e4 * (opt.beams - 1));
      });
    }
    if (t->type == CommandType::kSRN && name == "DeviceIdent") {
      // Two strings, name and version; CoLa-B gives each a u16 length.
      const std::string ident = !opt.ident.empty()                    ? opt.ident
                                : opt.model == EmulatedModel::kLms1xx ? "LMS1xxxx"
                                : opt.model == EmulatedModel::kLms5xx ? "LMS5xx"
                                                                      : "TiM5xx";
      constexpr std::string_view kVersion = "V1.0-emu";
      return reply([&](auto& w) {
        w.command("sRA DeviceIdent");
        if (opt.encoding == Encoding::kColaB) {
          w.u16(static_cast<std::uint16_t>(ident.size())).chars(ident);
          w.u16(static_cast<std::uint16_t>(kVersion.size())).chars(kVersion);
        } else {
          w.string(ident).string(kVersion);
        }
      });
    }
    if (t->type == CommandType::kSRN && name == "FirmwareVersion") {
      return reply([&](auto& w) { w.command("sRA " + std::string(name)).string("V1.0-emu"); });
    }
    if (t->type == CommandType::kSMN && name == "LMCstartmeas") {
      return reply([](auto& w) { w.command("sAN LMCstartmeas").u8(0); });
    }
    if (t->type == CommandType::kSMN && name == "LMCstopmeas") {
      return reply([](auto& w) { w.command("sAN LMCstopmeas").u8(0); });
    }
    if (t->type == CommandType::kSMN && name == "Run") {
      return reply([](auto& w) { w.command("sAN Run").u8(1); });
    }
    if (t->type == CommandType::kSEN && name == "LMDscandata") {
      const auto on = sick::parse_answer_byte(*t, CommandType::kSEN, "LMDscandata");
      const bool start = on && *on == 1;
      reply([&](auto& w) { w.command("sEA LMDscandata").u8(start ? 1 : 0); });
      if (start && !subscribed) {
        subscribed = true;
        stream_start = now;
        next_scan = now;
        session_scans = 0;
      } else if (!start) {
        subscribed = false;
      }
      return;
    }
    if (t->type == CommandType::kSRN && name == "LMDscandata") {
      if (prepared) send_prepared();  // one frame buffer: flush the streamed scan first
      send_scan(now, CommandType::kSRA, now);
      return;
    }
    const auto code = t->type == CommandType::kSMN ? sick::SopasError::kMethodUnknownIndex
                                                   : sick::SopasError::kVariableUnknownIndex;
    error_answer(static_cast<std::uint16_t>(code));
  }

  /// Encodes and sends at once (polled scans).
  void send_scan(MonoTimeNs first_beam, CommandType type, MonoTimeNs tx) {
    encode_scan(first_beam, type, tx);
    send_prepared();
  }

  // The streamed scan being prepared: encoded when its sweep starts, sent when the sweep is done
  // (plus the emulated jitter), so the ray-casting time never delays the telegram.
  bool prepared{false};
  CommandType prepared_type{CommandType::kSSN};
  std::size_t prepared_size{0};
  bool prepared_corrupt{false};
  SickTruth prepared_truth;

  /// Encodes the scan whose beam 0 is at `first_beam`, transmitted at `tx`, into `frame`.
  void encode_scan(MonoTimeNs first_beam, CommandType type, MonoTimeNs tx) {
    const double t_s = 1e-9 * static_cast<double>(first_beam - t0);
    const std::size_t n = opt.range_source ? std::min(opt.range_source(t_s, ranges), ranges.size())
                                           : lidar->ranges(t_s, ranges);
    prepared_obstacle = obstacle.load();
    if (prepared_obstacle) {
      const double r = 0.5 * opt.step_obstacle_diameter_m;
      add_circle(n, opt.step_obstacle_distance_m + r, 0.0, r);
    }
    if (opt.moving_target.enabled) {
      const auto [x, y] = moving_target_position(opt.moving_target, first_beam);
      add_circle(n, x, y, 0.5 * opt.moving_target.diameter_m);
    }
    const float mm_per_raw = opt.scale_factor;
    for (std::size_t i = 0; i < n; ++i) {
      const float r = ranges[i];
      const bool valid = !opt.blinded && std::isfinite(r) && r > 0.0F && r <= opt.max_range_m;
      const float mm = opt.near_field_blocked ? 30.0F : r * 1000.0F;
      const float raw = valid || opt.near_field_blocked ? std::round(mm / mm_per_raw) : 0.0F;
      dist[i] = static_cast<std::uint16_t>(std::clamp(raw, 0.0F, 65535.0F));
      dist2[i] = dist[i];
      rssi[i] =
          valid ? static_cast<std::uint16_t>(opt.model == EmulatedModel::kLms1xx ? 200 : 8000) : 0;
    }
    const std::span<const std::uint16_t> d(dist.data(), n), d2(dist2.data(), n), rs(rssi.data(), n);
    std::array<sick::ChannelSpec, 3> ch{};
    std::size_t nch = 0;
    ch[nch++] = sick::ChannelSpec{"DIST1", 16, opt.scale_factor, 0.0F, start_1e4, step_1e4, d};
    if (opt.model == EmulatedModel::kLms5xx) {
      ch[nch++] = sick::ChannelSpec{"DIST2", 16, opt.scale_factor, 0.0F, start_1e4, step_1e4, d2};
    }
    ch[nch++] = sick::ChannelSpec{
        "RSSI1",   opt.model == EmulatedModel::kLms1xx ? std::uint8_t{8} : std::uint8_t{16},
        1.0F,      0.0F,
        start_1e4, step_1e4,
        rs};
    sick::ScanDataSpec spec;
    spec.type = type;
    spec.header.device_number = 1;
    spec.header.serial_number = 18480390;
    spec.header.device_status = opt.device_status;
    ++counter;
    spec.header.telegram_counter = counter;
    spec.header.scan_counter = counter;
    const std::uint32_t power_on = device_us(first_beam);
    spec.header.time_since_power_on_us = power_on;
    spec.header.time_of_transmission_us = device_us(tx);
    spec.header.scan_frequency_centihz = static_cast<std::uint32_t>(std::lround(opt.rate_hz * 100));
    const double step_deg = step_1e4 * 1e-4;
    spec.header.measurement_frequency_100hz =
        static_cast<std::uint32_t>(std::lround(360.0 / step_deg * opt.rate_hz / 100.0));
    spec.channels = std::span<const sick::ChannelSpec>(ch.data(), nch);
    if (!opt.device_name.empty()) spec.name = std::string_view(opt.device_name);
    const std::uint64_t secs = power_on / 1'000'000U;
    spec.time = sick::DeviceTime{1970,
                                 1,
                                 static_cast<std::uint8_t>(1 + secs / 86400),
                                 static_cast<std::uint8_t>((secs / 3600) % 24),
                                 static_cast<std::uint8_t>((secs / 60) % 60),
                                 static_cast<std::uint8_t>(secs % 60),
                                 power_on % 1'000'000U};
    const auto size = sick::encode_scan_data(spec, opt.encoding, frame);
    if (!size) return;
    std::span<std::byte> bytes(frame.data(), *size);
    ++scans_total;
    const bool corrupt =
        type == CommandType::kSSN && opt.corrupt_every > 0 && scans_total % opt.corrupt_every == 0;
    prepared = true;
    prepared_type = type;
    prepared_size = *size;
    prepared_corrupt = corrupt;
    prepared_truth = SickTruth{counter, power_on, first_beam, corrupt};
    if (corrupt) {
      if (opt.encoding == Encoding::kColaB) {
        bytes.back() ^= std::byte{0xFF};  // bad checksum
      } else {
        // A non-hex character in a data token: the telegram no longer parses.
        for (std::size_t i = bytes.size() / 2; i + 1 < bytes.size(); ++i) {
          const char c = static_cast<char>(bytes[i]);
          if ((c >= '0' && c <= '9') || (c >= 'A' && c <= 'F')) {
            bytes[i] = std::byte{'Z'};
            break;
          }
        }
      }
    }
  }

  /// A circle of radius r centred at (cx, cy) in the device frame (the step obstacle, the moving
  /// target); each beam that hits it ends on its near side.
  void add_circle(std::size_t n, double cx, double cy, double r) {
    const double fov = opt.fov_deg * M_PI / 180.0;
    const double step = n > 1 ? fov / static_cast<double>(n - 1) : 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      const double a = -0.5 * fov + static_cast<double>(i) * step;  // 0 = straight ahead
      // Ray p = s (cos a, sin a), s > 0, against |p - (cx, cy)| = r.
      const double b = cx * std::cos(a) + cy * std::sin(a);
      const double disc = b * b - (cx * cx + cy * cy - r * r);
      if (disc < 0.0 || b <= 0.0) continue;
      const double s = b - std::sqrt(disc);
      if (s > 0.0 && (!std::isfinite(ranges[i]) || ranges[i] <= 0.0 || s < ranges[i])) {
        ranges[i] = static_cast<float>(s);
      }
    }
  }

  void send_prepared() {
    if (!prepared) return;
    prepared = false;
    if (prepared_corrupt) {
      static constexpr char kJunk[] = "\x03junk\x01";
      send_bytes(std::as_bytes(std::span(kJunk, sizeof kJunk - 1)), false);
    }
    const bool streamed = prepared_type == CommandType::kSSN;
    if (streamed) {
      // Registered before the bytes are queued: the write that completes it stamps it.
      std::lock_guard lock(mutex);
      sent.push_back(SickSentTelegram{next_sequence, prepared_truth.scan_counter, prepared_obstacle,
                                      prepared_truth.first_beam_ns, 0});
      if (sent.size() > kTruthCapacity) sent.pop_front();
      pending.push_back(PendingTelegram{bytes_queued + prepared_size, next_sequence});
      ++next_sequence;
    }
    send_bytes(std::span<const std::byte>(frame.data(), prepared_size), true);
    std::lock_guard lock(mutex);
    ++stats.scans_sent;
    if (prepared_corrupt) ++stats.corrupted;
    truth.push_back(prepared_truth);
    if (truth.size() > kTruthCapacity) truth.pop_front();
  }

  void stream(MonoTimeNs now) {
    if (!subscribed || client_fd < 0 || stalled) return;
    const double since = 1e-9 * static_cast<double>(now - stream_start);
    if (opt.disconnect_after_s > 0.0 && disconnects_done < opt.disconnect_count &&
        since >= opt.disconnect_after_s) {
      ++disconnects_done;
      {
        std::lock_guard lock(mutex);
        ++stats.disconnects_injected;
      }
      close_client();
      return;
    }
    if (opt.stall_after_s > 0.0 && !stall_done && since >= opt.stall_after_s) {
      stall_done = true;
      stalled = true;
      std::lock_guard lock(mutex);
      ++stats.stalls_injected;
      return;
    }
    const auto period = static_cast<MonoTimeNs>(1e9 / opt.rate_hz);
    const auto sweep = static_cast<MonoTimeNs>(static_cast<double>(period) * opt.fov_deg / 360.0);
    // Beam 0 of scan k is measured at next_scan; the telegram leaves when the sweep is done,
    // plus the emulated network jitter.
    for (int guard = 0; client_fd >= 0 && guard < 100; ++guard) {
      if (!prepared && now >= next_scan)
        encode_scan(next_scan, CommandType::kSSN, next_scan + sweep);
      if (!prepared || now < next_scan + sweep + jitter_for(session_scans)) break;
      send_prepared();
      next_scan += period;
      ++session_scans;
      if (now - next_scan > 10 * period) next_scan = now;  // fell far behind: skip, like a device
    }
  }

  MonoTimeNs jitter_for(std::uint64_t k) {
    if (opt.latency_jitter_s <= 0.0) return 0;
    // Deterministic per scan, so repeated calls for the same scan agree.
    std::mt19937_64 g(opt.seed * 1000003ULL + k);
    return static_cast<MonoTimeNs>(
        std::uniform_real_distribution<double>(0.0, opt.latency_jitter_s)(g) * 1e9);
  }

  MonoTimeNs next_event(MonoTimeNs now) {
    if (!subscribed || client_fd < 0 || stalled) return now + 10'000'000;
    const auto period = static_cast<MonoTimeNs>(1e9 / opt.rate_hz);
    const auto sweep = static_cast<MonoTimeNs>(static_cast<double>(period) * opt.fov_deg / 360.0);
    const MonoTimeNs due = prepared ? next_scan + sweep + jitter_for(session_scans) : next_scan;
    return std::min(now + 10'000'000, due);
  }
};

std::array<double, 2> moving_target_position(const MovingTarget& target, MonoTimeNs t_ns) {
  const double length = std::hypot(target.x1_m - target.x0_m, target.y1_m - target.y0_m);
  if (!(length > 0.0) || !(target.speed_mps > 0.0)) return {target.x0_m, target.y0_m};
  const double walked = target.speed_mps * 1e-9 * static_cast<double>(t_ns - target.origin_ns);
  const double phase = std::fmod(std::fmod(walked, 2.0 * length) + 2.0 * length, 2.0 * length);
  const double f = (phase <= length ? phase : 2.0 * length - phase) / length;
  return {target.x0_m + f * (target.x1_m - target.x0_m),
          target.y0_m + f * (target.y1_m - target.y0_m)};
}

Expected<std::unique_ptr<SickEmulator>, std::string> SickEmulator::create(
    const SickEmulatorOptions& options) {
  if (options.beams < 2 || options.beams > 10000) return Unexpected{std::string("beams: 2..10000")};
  if (!(options.fov_deg > 0.0 && options.fov_deg <= 360.0)) {
    return Unexpected{std::string("fov-deg: (0, 360]")};
  }
  if (!(options.rate_hz > 0.0 && options.rate_hz <= 200.0)) {
    return Unexpected{std::string("rate-hz: (0, 200]")};
  }
  if (!(options.scale_factor > 0.0F)) return Unexpected{std::string("scale factor must be > 0")};
  auto world = sim::SimWorld::from_scenario(options.scenario);
  if (!world) return Unexpected{"scenario: " + world.error()};
  auto impl = std::make_unique<Impl>(std::move(world.value()));
  impl->opt = options;
  impl->framer.emplace(options.encoding, 65536);
  impl->rng.seed(options.seed);
  sim::SimLidarParams lp;
  lp.fov_rad = options.fov_deg * M_PI / 180.0;
  lp.beams = options.beams;
  lp.max_range_m = options.max_range_m;
  lp.range_noise_m = options.range_noise_m;
  const sim::LidarMount mount{options.mount.x_m, options.mount.y_m, options.mount.z_m,
                              options.mount.yaw_rad};
  impl->t0 = mono_now();
  impl->lidar = std::make_unique<sim::SimLidar>(impl->world, mount, lp, impl->t0, options.seed);
  const auto beams = static_cast<std::size_t>(options.beams);
  impl->ranges.resize(beams);
  impl->dist.resize(beams);
  impl->dist2.resize(beams);
  impl->rssi.resize(beams);
  impl->frame.resize(sick::max_scan_frame_bytes(beams, 3, options.encoding) + 512);
  // Device angles: 90 deg = forward, counter-clockwise (TiM/LMS1xx/LMS5xx).
  const double step_deg = options.fov_deg / (options.beams - 1);
  impl->step_1e4 = static_cast<std::uint16_t>(std::lround(step_deg * 1e4));
  impl->start_1e4 = static_cast<std::int32_t>(std::lround((90.0 - options.fov_deg / 2.0) * 1e4));

  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd < 0) return Unexpected{std::string("socket: ") + std::strerror(errno)};
  const int one = 1;
  (void)setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(options.port);
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::bind(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0 ||
      ::listen(fd, 4) != 0) {
    const std::string err = std::strerror(errno);
    ::close(fd);
    return Unexpected{"bind/listen 127.0.0.1:" + std::to_string(options.port) + ": " + err};
  }
  socklen_t len = sizeof addr;
  getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
  impl->listen_fd = fd;
  auto emu = std::unique_ptr<SickEmulator>(new SickEmulator(std::move(impl)));
  emu->port_ = ntohs(addr.sin_port);
  return emu;
}

SickEmulator::SickEmulator(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

SickEmulator::~SickEmulator() {
  impl_->close_client();
  if (impl_->listen_fd >= 0) ::close(impl_->listen_fd);
}

SickEmulatorStats SickEmulator::stats() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->stats;
}

std::vector<SickTruth> SickEmulator::truth() const {
  std::lock_guard lock(impl_->mutex);
  return {impl_->truth.begin(), impl_->truth.end()};
}

void SickEmulator::set_obstacle(bool present) {
  impl_->obstacle.store(present);
}

bool SickEmulator::obstacle() const {
  return impl_->obstacle.load();
}

std::vector<SickSentTelegram> SickEmulator::sent_since(std::uint64_t sequence) const {
  std::lock_guard lock(impl_->mutex);
  std::vector<SickSentTelegram> out;
  const auto& sent = impl_->sent;
  if (sent.empty()) return out;
  std::size_t i = 0;
  if (sequence > sent.front().sequence) {
    i = static_cast<std::size_t>(
        std::min<std::uint64_t>(sequence - sent.front().sequence, sent.size()));
  }
  out.assign(sent.begin() + static_cast<std::ptrdiff_t>(i), sent.end());
  return out;
}

std::uint64_t SickEmulator::next_sequence() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->next_sequence;
}

void SickEmulator::run(const std::atomic<bool>& stop) {
  Impl& s = *impl_;
  (void)prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL);  // this thread's sleeps end on time
  const MonoTimeNs end =
      s.opt.duration_s > 0.0 ? mono_now() + static_cast<MonoTimeNs>(s.opt.duration_s * 1e9) : 0;
  while (!stop.load() && !stop_.load()) {
    MonoTimeNs now = mono_now();
    if (end != 0 && now >= end) break;
    pollfd fds[2] = {{s.listen_fd, POLLIN, 0}, {s.client_fd, POLLIN, 0}};
    if (!s.out_queue.empty()) fds[1].events |= POLLOUT;
    // Sleep in poll() for whole milliseconds, then to the exact send moment with
    // clock_nanosleep: scans leave on time (their stamps are the ground truth of the clock test).
    const MonoTimeNs wake = s.next_event(now);
    const int timeout_ms =
        static_cast<int>(std::clamp<MonoTimeNs>((wake - now) / 1'000'000, 0, 10));
    int r = ::poll(fds, s.client_fd >= 0 ? 2 : 1, timeout_ms);
    now = mono_now();
    if (r == 0 && wake > now && wake - now < 2'000'000) {
      const timespec ts{static_cast<time_t>(wake / 1'000'000'000),
                        static_cast<long>(wake % 1'000'000'000)};
      clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
      now = mono_now();
    }
    if (r > 0 && (fds[0].revents & POLLIN) != 0) {
      const int c = ::accept4(s.listen_fd, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
      if (c >= 0) {
        if (s.client_fd >= 0) {
          ::close(c);  // one client at a time, like a device with one CoLa port in use
        } else {
          const int one = 1;
          (void)setsockopt(c, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
          s.client_fd = c;
          s.framer->reset();
          std::lock_guard lock(s.mutex);
          ++s.stats.connections;
        }
      }
    }
    if (s.client_fd >= 0 && r > 0 && (fds[1].revents & (POLLIN | POLLHUP | POLLERR)) != 0) {
      for (;;) {
        auto area = s.framer->write_area();
        if (area.empty()) {
          while (!s.framer->next().empty()) {
          }
          area = s.framer->write_area();
        }
        const ssize_t n = ::recv(s.client_fd, area.data(), area.size(), MSG_DONTWAIT);
        if (n == 0 || (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR)) {
          s.close_client();
          break;
        }
        if (n < 0) break;
        s.framer->commit(static_cast<std::size_t>(n));
        // A stalled device no longer answers either.
        for (auto p = s.framer->next(); !p.empty() && s.client_fd >= 0; p = s.framer->next()) {
          if (!s.stalled) s.handle_request(p, now);
        }
        if (s.client_fd < 0) break;
      }
    }
    if (s.client_fd >= 0 && !s.out_queue.empty()) s.flush();
    s.stream(now);
  }
  s.close_client();
}

}  // namespace safetrack::tools
