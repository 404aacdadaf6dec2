#include "safetrack/tools/hokuyo_emulator.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <deque>
#include <limits>
#include <numbers>
#include <random>
#include <vector>

#include "safetrack/drivers/hokuyo/scip.hpp"
#include "safetrack/drivers/hokuyo/scip_reply.hpp"
#include "safetrack/drivers/hokuyo/scip_writer.hpp"
#include "safetrack/drivers/sim/sim_world.hpp"

namespace safetrack::tools::hokuyo {

namespace scip = safetrack::drivers::hokuyo;

namespace {

// PP values: UTM-30LX-EW from the protocol reference; UST-10LX second-hand (public emulators
// and drivers), not checked against a device.
constexpr ModelSpec kUtm{
    "UTM-30LX-EW", "SOKUIKI Sensor UTM-30LX-EW (emulated)", 23, 60000, 1440, 0, 1080, 540, 2400};
constexpr ModelSpec kUst{
    "UST-10LX", "SOKUIKI Sensor UST-10LX (emulated)", 20, 30000, 1440, 0, 1080, 540, 2400};

/// The error code sent for "no echo" (below DMIN, so never a range).
constexpr std::uint32_t kNoEchoCode = 1;
constexpr std::size_t kTruthRing = 4096;
constexpr std::size_t kSentCapacity = 100000;  // step-mode records kept
constexpr std::size_t kMaxPendingBytes = 4U << 20U;

MonoTimeNs now_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<MonoTimeNs>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

MonoTimeNs seconds(double s) {
  return static_cast<MonoTimeNs>(s * 1e9);
}

}  // namespace

const ModelSpec& model_spec(EmulatedModel m) {
  return m == EmulatedModel::kUst10lx ? kUst : kUtm;
}

std::optional<EmulatedModel> model_from_name(std::string_view name) {
  if (name == "utm-30lx-ew") return EmulatedModel::kUtm30lxEw;
  if (name == "ust-10lx") return EmulatedModel::kUst10lx;
  return std::nullopt;
}

namespace {
/// The simulated beams: one per device step from AMIN to AMAX, out to DMAX.
sim::SimLidarParams lidar_params(const ModelSpec& spec, const EmulatorOptions& o) {
  sim::SimLidarParams p;
  p.fov_rad = static_cast<double>(spec.amax - spec.amin) * 2.0 * std::numbers::pi /
              static_cast<double>(spec.ares);
  p.beams = static_cast<int>(spec.amax - spec.amin + 1);
  p.max_range_m = spec.dmax_mm / 1000.0;
  p.range_noise_m = o.range_noise_m;
  return p;
}
}  // namespace

struct HokuyoEmulator::Loop {
  struct Truth {
    std::uint32_t stamp_ms{0};
    MonoTimeNs first_beam_ns{0};
    bool used{false};
  };

  Loop(const EmulatorOptions& o, sim::SimWorld w, MonoTimeNs epoch)
      : options(o),
        spec(model_spec(o.model)),
        world(std::move(w)),
        lidar(world, o.mount, lidar_params(spec, o), epoch, o.seed),
        rng(o.seed ^ 0x5A5AU),
        epoch_ns(epoch) {
    const std::size_t beams = spec.amax - spec.amin + 1;
    ranges_m.resize(beams);
    raw_mm.resize(beams);
    values.resize(beams);
    intensities.resize(beams);
    period_host_ns = 60.0e9 / spec.scan_rpm / (1.0 + o.clock_drift_ppm * 1e-6);
    step_host_ns = period_host_ns / spec.ares;
  }

  const EmulatorOptions& options;
  const ModelSpec& spec;
  sim::SimWorld world;
  sim::SimLidar lidar;
  std::mt19937_64 rng;
  MonoTimeNs epoch_ns;
  double period_host_ns{25e6};
  double step_host_ns{25e6 / 1440};
  std::vector<float> ranges_m;
  std::vector<std::uint32_t> raw_mm, values, intensities;
  std::string scratch;

  int client{-1};
  std::string in;
  std::string out;
  std::size_t out_off{0};
  MonoTimeNs next_write_ns{0};

  bool laser_on{false};
  bool time_adjust{false};
  bool streaming{false};
  scip::ScanRequest request;
  std::string tag;
  int remaining{0};  ///< continuous: scans still to send; 0 = for ever
  int skip_left{0};
  std::int64_t rotation{0};  ///< next rotation to consider
  bool disconnected{false};
  std::uint64_t scan_counter{0};

  std::array<Truth, kTruthRing> truth{};
  std::size_t truth_next{0};

  // Step mode (guarded by HokuyoEmulator::mutex_ like the rest of the loop's state)
  std::atomic<bool> obstacle{false};
  std::uint64_t bytes_queued{0};  ///< bytes ever appended to `out`
  std::uint64_t bytes_sent{0};    ///< bytes ever written (or dropped with the session)
  struct Pending {
    std::uint64_t end_offset;
    std::uint64_t sequence;
  };
  std::deque<Pending> pending;
  std::deque<HokuyoSentScan> sent;
  std::uint64_t next_sequence{0};

  void wrote(std::size_t n, EmulatorStats& stats) {
    bytes_sent += n;
    if (pending.empty() || pending.front().end_offset > bytes_sent) return;
    const MonoTimeNs now = now_ns();
    while (!pending.empty() && pending.front().end_offset <= bytes_sent) {
      const std::uint64_t seq = pending.front().sequence;
      pending.pop_front();
      ++stats.scans_written;  // its last byte is now written
      if (!sent.empty() && seq >= sent.front().sequence) {
        sent[static_cast<std::size_t>(seq - sent.front().sequence)].last_byte_ns = now;
      }
    }
  }

  /// The step obstacle: a circle centred straight ahead; beams that hit it end on its near side.
  void add_step_obstacle() {
    const double r = 0.5 * options.step_obstacle_diameter_m;
    const double cx = options.step_obstacle_distance_m + r;
    for (std::size_t i = 0; i < ranges_m.size(); ++i) {
      const double a = (static_cast<double>(spec.amin + i) - static_cast<double>(spec.afrt)) * 2.0 *
                       std::numbers::pi / static_cast<double>(spec.ares);
      const double b = cx * std::cos(a);
      const double disc = b * b - (cx * cx - r * r);
      if (disc < 0.0 || b <= 0.0) continue;
      const double d = b - std::sqrt(disc);
      const float cur = ranges_m[i];
      if (d > 0.0 && (!std::isfinite(cur) || cur <= 0.0F || d < cur)) {
        ranges_m[i] = static_cast<float>(d);
      }
    }
  }

  double device_ms(MonoTimeNs host) const {
    return options.clock_start_ms +
           1e-6 * static_cast<double>(host - epoch_ns) * (1.0 + options.clock_drift_ppm * 1e-6);
  }
  std::uint32_t device_stamp(MonoTimeNs host) const {
    const double ms = std::floor(device_ms(host));
    const auto wrapped =
        static_cast<std::int64_t>(ms) % static_cast<std::int64_t>(scip::kTimestampModulus);
    return static_cast<std::uint32_t>(wrapped < 0 ? wrapped + scip::kTimestampModulus : wrapped);
  }
  MonoTimeNs rotation_start(std::int64_t k) const {
    return epoch_ns +
           static_cast<MonoTimeNs>(std::llround(static_cast<double>(k) * period_host_ns));
  }
  MonoTimeNs step_time(std::int64_t k, std::uint32_t step) const {
    return rotation_start(k) + static_cast<MonoTimeNs>(std::llround(step * step_host_ns));
  }
  MonoTimeNs send_time(std::int64_t k) const {
    return step_time(k, request.end_step + 1U) + seconds(options.processing_delay_s);
  }
  /// First rotation whose first requested step is after `host`.
  std::int64_t first_rotation_after(MonoTimeNs host) const {
    const double x =
        (static_cast<double>(host - epoch_ns) - request.start_step * step_host_ns) / period_host_ns;
    return std::max<std::int64_t>(0, static_cast<std::int64_t>(std::ceil(x)));
  }

  void reset_session() {
    in.clear();
    bytes_sent += out.size() - out_off;  // dropped: those scans never complete
    pending.clear();
    out.clear();
    out_off = 0;
    laser_on = false;
    time_adjust = false;
    streaming = false;
  }

  void append(std::string_view s) {
    if (out.size() - out_off + s.size() > kMaxPendingBytes) return;  // client not reading
    out.append(s);
    bytes_queued += s.size();
  }

  void reply(std::string_view echo, std::string_view status) {
    std::array<char, 128> buf{};
    scip::ReplyWriter w(buf);
    w.echo(echo).status(status).end();
    append(w.view());
  }

  void reply_key_values(std::string_view echo,
                        std::initializer_list<std::pair<std::string_view, std::string>> kvs) {
    std::array<char, 1024> buf{};
    scip::ReplyWriter w(buf);
    w.echo(echo).status("00");
    for (const auto& [k, v] : kvs) w.key_value(k, v);
    w.end();
    append(w.view());
  }

  std::string model_name() const {
    return options.model_name.empty() ? std::string(spec.name) : options.model_name;
  }

  /// Handles one command line (tag included); answers are appended to `out`.
  void command(std::string_view line, MonoTimeNs now, EmulatorStats& stats) {
    ++stats.commands;
    const std::size_t semi = line.find(';');
    const std::string_view cmd = line.substr(0, semi);
    const std::string_view cmd_tag =
        semi == std::string_view::npos ? std::string_view{} : line.substr(semi + 1);
    if (!options.status_error.empty() && cmd.starts_with(options.status_error_command)) {
      reply(line, options.status_error);
      return;
    }
    if (cmd == "VV") {
      reply_key_values(line,
                       {{"VEND", options.vendor.empty() ? std::string("Hokuyo Automatic Co.,Ltd.")
                                                        : options.vendor},
                        {"PROD", std::string(spec.product)},
                        {"FIRM", "1.0.0(safetrack emulator)"},
                        {"PROT", "SCIP 2.0"},
                        {"SERI", "H0000001"}});
    } else if (cmd == "PP") {
      reply_key_values(line, {{"MODL", model_name()},
                              {"DMIN", std::to_string(spec.dmin_mm)},
                              {"DMAX", std::to_string(spec.dmax_mm)},
                              {"ARES", std::to_string(spec.ares)},
                              {"AMIN", std::to_string(spec.amin)},
                              {"AMAX", std::to_string(spec.amax)},
                              {"AFRT", std::to_string(spec.afrt)},
                              {"SCAN", std::to_string(spec.scan_rpm)}});
    } else if (cmd == "II") {
      std::array<char, 8> hex{};
      std::snprintf(hex.data(), hex.size(), "%06X", device_stamp(now));
      reply_key_values(line, {{"MODL", model_name()},
                              {"LASR", laser_on ? "ON" : "OFF"},
                              {"SCSP", std::to_string(spec.scan_rpm)},
                              {"MESM", streaming ? "Measuring" : "Idle"},
                              {"SBPS", "Ethernet 100 [Mbps]"},
                              {"TIME", std::string(hex.data())},
                              {"STAT", "Sensor works well."}});
    } else if (cmd == "BM") {
      reply(line, laser_on ? "02" : "00");
      laser_on = true;
    } else if (cmd == "QT" || cmd == "RS" || cmd == "RT") {
      if (cmd == "QT") ++stats.quits;
      streaming = false;
      laser_on = false;
      if (cmd != "QT") time_adjust = false;
      reply(line, "00");
    } else if (cmd == "TM0") {
      time_adjust = true;
      reply(line, "00");
    } else if (cmd == "TM1") {
      if (!time_adjust) {
        reply(line, "01");
        return;
      }
      std::array<char, 64> buf{};
      scip::ReplyWriter w(buf);
      w.echo(line).status("00").timestamp(device_stamp(now_ns())).end();
      append(w.view());
    } else if (cmd == "TM2") {
      time_adjust = false;
      reply(line, "00");
    } else if (cmd.size() >= 2 &&
               (cmd.starts_with("MD") || cmd.starts_with("MS") || cmd.starts_with("ME") ||
                cmd.starts_with("GD") || cmd.starts_with("GS") || cmd.starts_with("GE"))) {
      scan_command(line, cmd, cmd_tag, now);
    } else {
      reply(line, "0E");
    }
  }

  void scan_command(std::string_view line, std::string_view cmd, std::string_view cmd_tag,
                    MonoTimeNs now) {
    const auto echo = scip::parse_scan_echo(cmd);
    if (!echo) {
      reply(line, "01");
      return;
    }
    const scip::ScanRequest& r = echo->request;
    if (r.end_step < r.start_step) {
      reply(line, "05");
      return;
    }
    if (r.start_step < spec.amin || r.end_step > spec.amax) {
      reply(line, "04");
      return;
    }
    if (time_adjust) {
      reply(line, "10");
      return;
    }
    request = r;
    tag = std::string(cmd_tag);
    if (scip::is_continuous(r.command)) {
      laser_on = true;
      reply(line, "00");
      remaining = r.scan_count;
    } else {
      if (!laser_on) {
        reply(line, "10");
        return;
      }
      remaining = 1;
    }
    streaming = true;
    skip_left = 0;
    rotation = first_rotation_after(now);
  }

  void produce_scan(std::int64_t k, EmulatorStats& stats) {
    const MonoTimeNs rot = rotation_start(k);
    const MonoTimeNs first_beam = step_time(k, request.start_step);
    const std::uint32_t stamp = device_stamp(first_beam);
    const double t_s = 1e-9 * static_cast<double>(rot - epoch_ns);
    (void)lidar.ranges(t_s, ranges_m);
    const bool with_obstacle = obstacle.load();
    if (with_obstacle) add_step_obstacle();
    for (std::size_t i = 0; i < ranges_m.size(); ++i) {
      const float r = ranges_m[i];
      if (options.near_field_blocked) {
        raw_mm[i] = 40;
        continue;
      }
      if (options.blinded || !std::isfinite(r) || r <= 0.0F) {
        raw_mm[i] = kNoEchoCode;
        continue;
      }
      const auto mm = static_cast<std::uint32_t>(std::lround(r * 1000.0F));
      raw_mm[i] = mm > spec.dmax_mm ? kNoEchoCode : mm;
    }
    const std::uint32_t c = request.cluster == 0 ? 1 : request.cluster;
    const std::size_t n =
        scip::value_count(request.start_step, request.end_step, static_cast<std::uint8_t>(c));
    const bool with_i = scip::has_intensity(request.command);
    for (std::size_t j = 0; j < n; ++j) {
      const std::uint32_t s0 = request.start_step + static_cast<std::uint32_t>(j) * c;
      const std::uint32_t s1 = std::min<std::uint32_t>(s0 + c - 1, request.end_step);
      // The device reports a cluster's minimum valid range.
      std::uint32_t best = std::numeric_limits<std::uint32_t>::max();
      for (std::uint32_t s = s0; s <= s1; ++s) {
        const std::uint32_t v = raw_mm[s - spec.amin];
        if (v >= spec.dmin_mm) best = std::min(best, v);
      }
      values[j] = best == std::numeric_limits<std::uint32_t>::max() ? kNoEchoCode : best;
      if (with_i) {
        intensities[j] = values[j] >= spec.dmin_mm ? 500U + 40'000U / (1U + values[j] / 100U) : 0U;
      }
    }

    scip::ScanRequest echo_req = request;
    bool last = false;
    if (scip::is_continuous(request.command)) {
      if (request.scan_count > 0) {
        --remaining;
        echo_req.scan_count = static_cast<std::uint8_t>(std::max(remaining, 0));
        last = remaining <= 0;
      }
    } else {
      last = true;
    }
    auto echo_cmd = scip::encode_command(echo_req, tag);
    std::string_view echo = echo_cmd ? echo_cmd->view() : std::string_view{"MD\n"};
    echo.remove_suffix(1);
    scratch.resize(scip::scan_reply_bytes(echo.size(), n, scip::chars_per_step(request.command)) +
                   16);
    scip::ReplyWriter w(scratch);
    if (!options.scan_status.empty()) {
      // A device in trouble sends its status in place of the scan, without data.
      w.echo(echo).status(options.scan_status).end();
      append(w.view());
      ++stats.scans_sent;
      return;
    }
    w.echo(echo)
        .status(scip::is_continuous(request.command) ? "99" : "00")
        .timestamp(stamp)
        .data(std::span<const std::uint32_t>(values.data(), n),
              with_i ? std::span<const std::uint32_t>(intensities.data(), n)
                     : std::span<const std::uint32_t>{},
              scip::range_chars(request.command))
        .end();
    std::string_view text = w.view();
    ++scan_counter;
    if (options.corrupt_every > 0 &&
        scan_counter % static_cast<std::uint64_t>(options.corrupt_every) == 0) {
      // Change one data char to another valid one: only the line checksum can tell.
      const std::size_t pos = echo.size() + 1 + 4 + 6;
      if (pos < w.size()) scratch[pos] = scratch[pos] == '0' ? '1' : '0';
      ++stats.scans_corrupted;
    }
    const std::uint64_t queued_before = bytes_queued;
    append(text);
    if (bytes_queued != queued_before) {
      sent.push_back(HokuyoSentScan{next_sequence, stamp, with_obstacle, first_beam, 0});
      if (sent.size() > kSentCapacity) sent.pop_front();
      pending.push_back(Pending{bytes_queued, next_sequence});
      ++next_sequence;
    }
    ++stats.scans_sent;
    truth[truth_next] = Truth{stamp, first_beam, true};
    truth_next = (truth_next + 1) % kTruthRing;
    if (last) streaming = false;
  }
};

HokuyoEmulator::HokuyoEmulator(const EmulatorOptions& options) : options_(options) {}

Expected<std::unique_ptr<HokuyoEmulator>, std::string> HokuyoEmulator::create(
    const EmulatorOptions& options) {
  Expected<sim::SimWorld, std::string> world = sim::SimWorld::from_scenario(options.scenario);
  if (!world) return Unexpected{"unknown scenario '" + options.scenario + "': " + world.error()};
  if (!options.status_error.empty() && options.status_error.size() != 2) {
    return Unexpected{std::string("--status-error must be a 2-char status code, e.g. 01")};
  }
  if (!options.scan_status.empty() && options.scan_status.size() != 2) {
    return Unexpected{std::string("--scan-status must be a 2-char status code, e.g. 50")};
  }
  std::unique_ptr<HokuyoEmulator> e(new HokuyoEmulator(options));

  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(options.port);
  if (inet_pton(AF_INET, options.bind_address.c_str(), &addr.sin_addr) != 1) {
    return Unexpected{"bad bind address '" + options.bind_address + "' (numeric IPv4 only)"};
  }
  e->listen_fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (e->listen_fd_ < 0) return Unexpected{std::string("socket: ") + std::strerror(errno)};
  const int one = 1;
  (void)::setsockopt(e->listen_fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof(one));
  if (::bind(e->listen_fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) != 0) {
    return Unexpected{"bind " + options.bind_address + ":" + std::to_string(options.port) + ": " +
                      std::strerror(errno)};
  }
  if (::listen(e->listen_fd_, 4) != 0) {
    return Unexpected{std::string("listen: ") + std::strerror(errno)};
  }
  socklen_t len = sizeof(addr);
  (void)::getsockname(e->listen_fd_, reinterpret_cast<sockaddr*>(&addr), &len);
  e->port_ = ntohs(addr.sin_port);
  e->epoch_ns_ = now_ns();
  e->loop_ = std::make_unique<Loop>(e->options_, std::move(*world), e->epoch_ns_);
  return e;
}

HokuyoEmulator::~HokuyoEmulator() {
  stop();
  if (loop_ && loop_->client >= 0) ::close(loop_->client);
  if (listen_fd_ >= 0) ::close(listen_fd_);
}

void HokuyoEmulator::start() {
  if (thread_.joinable()) return;
  stop_.store(false);
  thread_ = std::thread([this] { run(); });
}

void HokuyoEmulator::stop() {
  request_stop();
  if (thread_.joinable()) thread_.join();
}

EmulatorStats HokuyoEmulator::stats() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  return stats_;
}

double HokuyoEmulator::device_ms(MonoTimeNs host_ns) const {
  return loop_->device_ms(host_ns);
}

std::optional<MonoTimeNs> HokuyoEmulator::true_first_beam_ns(std::uint32_t stamp_ms) const {
  const std::lock_guard<std::mutex> lock(mutex_);
  for (const Loop::Truth& t : loop_->truth) {
    if (t.used && t.stamp_ms == stamp_ms) return t.first_beam_ns;
  }
  return std::nullopt;
}

void HokuyoEmulator::set_obstacle(bool present) {
  loop_->obstacle.store(present);
}

bool HokuyoEmulator::obstacle() const {
  return loop_->obstacle.load();
}

std::vector<HokuyoSentScan> HokuyoEmulator::sent_since(std::uint64_t sequence) const {
  const std::lock_guard<std::mutex> lock(mutex_);
  const auto& sent = loop_->sent;
  std::vector<HokuyoSentScan> out;
  if (sent.empty()) return out;
  std::size_t i = 0;
  if (sequence > sent.front().sequence) {
    i = static_cast<std::size_t>(
        std::min<std::uint64_t>(sequence - sent.front().sequence, sent.size()));
  }
  out.assign(sent.begin() + static_cast<std::ptrdiff_t>(i), sent.end());
  return out;
}

std::uint64_t HokuyoEmulator::next_sequence() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  return loop_->next_sequence;
}

void HokuyoEmulator::run() {
  Loop& l = *loop_;
  const MonoTimeNs end_ns = options_.duration_s > 0.0 ? epoch_ns_ + seconds(options_.duration_s)
                                                      : std::numeric_limits<MonoTimeNs>::max();
  std::array<char, 4096> rx{};
  const auto close_client = [&l] {
    if (l.client >= 0) ::close(l.client);
    l.client = -1;
    l.reset_session();
  };

  while (!stop_.load(std::memory_order_relaxed)) {
    const MonoTimeNs now = now_ns();
    if (now >= end_ns) break;
    const double since_s = 1e-9 * static_cast<double>(now - epoch_ns_);
    const bool stalled =
        options_.stall_after_s > 0.0 && since_s >= options_.stall_after_s &&
        (options_.stall_for_s <= 0.0 || since_s < options_.stall_after_s + options_.stall_for_s);

    std::unique_lock<std::mutex> lock(mutex_);
    EmulatorStats& stats = stats_;
    stats.stalled = stalled;

    // Injected disconnect: once, with a client connected.
    if (options_.disconnect_after_s > 0.0 && !l.disconnected && l.client >= 0 &&
        since_s >= options_.disconnect_after_s) {
      close_client();
      l.disconnected = true;
      ++stats.disconnects;
    }

    // Scans due now.
    if (l.streaming) {
      while (l.streaming && now >= l.send_time(l.rotation)) {
        const std::int64_t k = l.rotation++;
        if (stalled) continue;  // the device is hung: nothing goes out
        if (l.skip_left > 0) {
          --l.skip_left;
          continue;
        }
        l.skip_left = l.request.skip;
        l.produce_scan(k, stats);
      }
    }

    // Write what is pending.
    if (l.client >= 0 && l.out_off < l.out.size() && !stalled &&
        (!options_.split_writes || now >= l.next_write_ns)) {
      std::size_t n = l.out.size() - l.out_off;
      if (options_.split_writes) {
        std::uniform_int_distribution<std::size_t> piece(1, 600);
        n = std::min(n, piece(l.rng));
      }
      const ssize_t sent =
          ::send(l.client, l.out.data() + l.out_off, n, MSG_DONTWAIT | MSG_NOSIGNAL);
      if (sent > 0) {
        l.out_off += static_cast<std::size_t>(sent);
        l.wrote(static_cast<std::size_t>(sent), stats);
        ++stats.write_chunks;
        if (l.out_off == l.out.size()) {
          l.out.clear();
          l.out_off = 0;
        }
        l.next_write_ns = now + 1'000'000;
      } else if (sent < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) {
        close_client();
      }
    }

    // Sleep until the next event: a scan, a write, input, or 5 ms.
    MonoTimeNs wake = now + 5'000'000;
    if (l.streaming) wake = std::min(wake, l.send_time(l.rotation));
    if (l.client >= 0 && l.out_off < l.out.size() && options_.split_writes) {
      wake = std::min(wake, l.next_write_ns);
    }
    lock.unlock();

    std::array<pollfd, 2> fds{};
    fds[0] = pollfd{listen_fd_, POLLIN, 0};
    nfds_t nfds = 1;
    if (l.client >= 0) {
      short events = POLLIN;
      if (l.out_off < l.out.size() && !options_.split_writes && !stalled) events |= POLLOUT;
      fds[1] = pollfd{l.client, events, 0};
      nfds = 2;
    }
    const MonoTimeNs wait = std::max<MonoTimeNs>(0, wake - now_ns());
    const timespec ts{static_cast<time_t>(wait / 1'000'000'000),
                      static_cast<long>(wait % 1'000'000'000)};
    if (::ppoll(fds.data(), nfds, &ts, nullptr) <= 0) continue;

    lock.lock();
    if ((fds[0].revents & POLLIN) != 0) {
      const int c = ::accept4(listen_fd_, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
      if (c >= 0) {
        close_client();  // one client at a time: the newest wins
        const int one = 1;
        (void)::setsockopt(c, IPPROTO_TCP, TCP_NODELAY, &one, sizeof(one));
        l.client = c;
        ++stats_.connections;
        continue;  // the new client's fds[1] entry is stale
      }
    }
    if (nfds == 2 && (fds[1].revents & (POLLIN | POLLHUP | POLLERR)) != 0) {
      const ssize_t n = ::recv(l.client, rx.data(), rx.size(), MSG_DONTWAIT);
      if (n == 0 || (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR)) {
        close_client();
        continue;
      }
      if (n > 0 && !stalled) {
        l.in.append(rx.data(), static_cast<std::size_t>(n));
        std::size_t lf = 0;
        while ((lf = l.in.find('\n')) != std::string::npos) {
          std::string line = l.in.substr(0, lf);
          l.in.erase(0, lf + 1);
          if (!line.empty() && line.back() == '\r') line.pop_back();
          if (!line.empty()) l.command(line, now_ns(), stats_);
        }
        if (l.in.size() > 4096) l.in.clear();  // no LF in 4 kB: not SCIP
      }
    }
  }
  const std::lock_guard<std::mutex> lock(mutex_);
  close_client();
}

}  // namespace safetrack::tools::hokuyo
