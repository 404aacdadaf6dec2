#include "safetrack/tools/latency/step.hpp"

#include <fcntl.h>
#include <limits.h>
#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <sched.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <mutex>
#include <optional>
#include <random>
#include <sstream>
#include <thread>

#include "safetrack/ipc/can/frame_codec.hpp"
#include "safetrack/ipc/dds/dds.hpp"
#include "safetrack/tools/hokuyo_emulator.hpp"
#include "safetrack/tools/latency/live.hpp"
#include "safetrack/tools/latency/report.hpp"
#include "sick_emulator.hpp"

namespace safetrack::tools::latency {

namespace dds = ipc::dds;
namespace fs = std::filesystem;

namespace {

constexpr int kExitOk = 0;
constexpr int kExitFailed = 1;
constexpr int kExitError = 2;
constexpr int kExitSkip = 77;

/// config/cyclonedds-loopback.xml inline: DDS stays on this host.
constexpr const char* kLoopbackDds =
    "<CycloneDDS><Domain Id=\"any\"><General><Interfaces><NetworkInterface name=\"lo\" "
    "multicast=\"false\"/></Interfaces><AllowMulticast>false</AllowMulticast>"
    "<DontRoute>true</DontRoute></General><Discovery><ParticipantIndex>auto</ParticipantIndex>"
    "<MaxAutoParticipantIndex>31</MaxAutoParticipantIndex><Peers><Peer address=\"127.0.0.1\"/>"
    "</Peers></Discovery></Domain></CycloneDDS>";

std::string self_dir() {
  std::array<char, PATH_MAX> buf{};
  const ssize_t n = readlink("/proc/self/exe", buf.data(), buf.size() - 1);
  if (n <= 0) return ".";
  return fs::path(std::string(buf.data(), static_cast<std::size_t>(n))).parent_path().string();
}

bool executable(const fs::path& p) {
  return access(p.c_str(), X_OK) == 0 && fs::is_regular_file(p);
}

/// --daemon, else the build tree's daemon/safetrackd/safetrackd next to tools/latency, else the
/// installed one beside this program, else PATH.
std::string find_daemon(const std::string& given) {
  if (!given.empty()) return given;
  const fs::path dir = self_dir();
  for (const fs::path& p : {dir / "../../daemon/safetrackd/safetrackd", dir / "safetrackd",
                            dir / "../sbin/safetrackd"}) {
    if (executable(p)) return fs::weakly_canonical(p).string();
  }
  if (const char* path = std::getenv("PATH")) {
    std::stringstream ss(path);
    std::string d;
    while (std::getline(ss, d, ':')) {
      if (!d.empty() && executable(fs::path(d) / "safetrackd")) return (fs::path(d) / "safetrackd");
    }
  }
  return "safetrackd";
}

/// A child process killed (SIGTERM, then SIGKILL) when this object goes.
class Child {
 public:
  Child() = default;
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;
  ~Child() { terminate(); }

  /// A busy loop pinned to `cpu`.
  bool start_hog(int cpu) {
    pid_ = fork();
    if (pid_ < 0) return false;
    if (pid_ == 0) {
      prctl(PR_SET_PDEATHSIG, SIGKILL);
      cpu_set_t set;
      CPU_ZERO(&set);
      CPU_SET(cpu, &set);
      sched_setaffinity(0, sizeof set, &set);
      volatile std::uint64_t x = 0;
      for (;;) x = x + 1;
    }
    return true;
  }

  /// `path` `args`, stdout and stderr to `log`.
  bool start(const std::string& path, const std::vector<std::string>& args,
             const std::string& log) {
    std::vector<std::string> all{path};
    all.insert(all.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (auto& a : all) argv.push_back(a.data());
    argv.push_back(nullptr);
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd < 0) return false;
    pid_ = fork();
    if (pid_ < 0) {
      ::close(fd);
      return false;
    }
    if (pid_ == 0) {
      prctl(PR_SET_PDEATHSIG, SIGTERM);
      // Time-sharing, whatever this thread runs at (--rt): the daemon sets its own threads'.
      sched_param sp{};
      sched_setscheduler(0, SCHED_OTHER, &sp);
      cpu_set_t all;
      CPU_ZERO(&all);
      for (int c = 0; c < CPU_SETSIZE; ++c) CPU_SET(c, &all);
      sched_setaffinity(0, sizeof all, &all);
      dup2(fd, STDOUT_FILENO);
      dup2(fd, STDERR_FILENO);
      execv(path.c_str(), argv.data());
      _exit(127);
    }
    ::close(fd);
    return true;
  }

  /// @return false once it has exited (status in exit_status()).
  bool running() {
    if (pid_ <= 0) return false;
    int st = 0;
    if (waitpid(pid_, &st, WNOHANG) == pid_) {
      status_ = st;
      pid_ = -1;
      return false;
    }
    return true;
  }
  int exit_status() const { return status_; }

  /// SIGTERM, up to 5 s, then SIGKILL. @return the wait status.
  int terminate() {
    if (pid_ <= 0) return status_;
    kill(pid_, SIGTERM);
    for (int i = 0; i < 500; ++i) {
      int st = 0;
      if (waitpid(pid_, &st, WNOHANG) == pid_) {
        pid_ = -1;
        status_ = st;
        return st;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    kill(pid_, SIGKILL);
    int st = 0;
    waitpid(pid_, &st, 0);
    pid_ = -1;
    status_ = st;
    return st;
  }

 private:
  pid_t pid_{-1};
  int status_{0};
};

std::string tail_of(const std::string& path, std::size_t bytes) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  const std::string s = ss.str();
  return s.size() > bytes ? s.substr(s.size() - bytes) : s;
}

void set_fifo(int priority) {
  sched_param p{};
  p.sched_priority = priority;
  (void)pthread_setschedparam(pthread_self(), SCHED_FIFO, &p);
}

/// The safety frames on a SocketCAN interface, each stamped (host monotonic) when this process
/// read it: the STOP frame of a step on the bus, in the same clock as the emulator's t0.
class CanListener {
 public:
  struct Frame {
    std::int64_t ns{0};
    bool valid{false};
    dds::SafetyCommandKind command{dds::SafetyCommandKind::kProtectiveStop};
  };
  ~CanListener() { stop(); }
  /// @return an error text, empty on success.
  std::string start(const std::string& interface, std::uint32_t can_id, std::uint16_t data_id) {
    fd_ = ::socket(PF_CAN, SOCK_RAW | SOCK_CLOEXEC, CAN_RAW);
    if (fd_ < 0) return std::string("CAN socket: ") + std::strerror(errno);
    const unsigned index = if_nametoindex(interface.c_str());
    if (index == 0) return "CAN interface " + interface + ": " + std::strerror(errno);
    can_filter f{};
    f.can_id = can_id;
    f.can_mask = CAN_SFF_MASK | CAN_EFF_FLAG | CAN_RTR_FLAG;
    (void)setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_FILTER, &f, sizeof f);
    sockaddr_can addr{};
    addr.can_family = AF_CAN;
    addr.can_ifindex = static_cast<int>(index);
    if (::bind(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) {
      return "CAN bind " + interface + ": " + std::strerror(errno);
    }
    thread_ = std::thread([this, data_id] { loop(data_id); });
    return {};
  }
  void stop() {
    stop_.store(true);
    if (thread_.joinable()) thread_.join();
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }
  /// Frames with index >= `from`.
  std::vector<Frame> since(std::size_t from) const {
    std::lock_guard lock(mutex_);
    if (from >= frames_.size()) return {};
    return {frames_.begin() + static_cast<std::ptrdiff_t>(from), frames_.end()};
  }

 private:
  void loop(std::uint16_t data_id) {
    while (!stop_.load()) {
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, 50) <= 0) continue;
      can_frame cf{};
      const ssize_t n = ::read(fd_, &cf, sizeof cf);
      const std::int64_t now = mono_now_ns();
      if (n != static_cast<ssize_t>(sizeof cf)) continue;
      Frame f;
      f.ns = now;
      const auto d =
          ipc::can::decode_safety(std::span<const std::uint8_t>(cf.data, cf.len), data_id);
      if (d) {
        f.valid = true;
        f.command = d->data.command;
      }
      std::lock_guard lock(mutex_);
      frames_.push_back(f);
    }
  }
  int fd_{-1};
  std::atomic<bool> stop_{false};
  std::thread thread_;
  mutable std::mutex mutex_;
  std::vector<Frame> frames_;
};

/// The emulated lidar of the step test, SICK or Hokuyo.
struct SentRecord {
  std::uint64_t sequence{0};
  std::uint32_t counter{0};  ///< SICK scan counter, Hokuyo time stamp [ms]
  bool obstacle{false};
  std::int64_t last_byte_ns{0};
};

class StepLidar {
 public:
  virtual ~StepLidar() = default;
  virtual std::uint16_t port() const = 0;
  virtual void set_obstacle(bool on) = 0;
  virtual std::uint64_t next_sequence() const = 0;
  virtual std::vector<SentRecord> sent_since(std::uint64_t seq) const = 0;
  /// Runs the emulator on a thread of its own (it inherits the caller's scheduling).
  virtual void start() = 0;
  virtual void stop() = 0;
};

class SickStepLidar final : public StepLidar {
 public:
  explicit SickStepLidar(std::unique_ptr<SickEmulator> e) : emu_(std::move(e)) {}
  ~SickStepLidar() override { SickStepLidar::stop(); }
  std::uint16_t port() const override { return emu_->port(); }
  void set_obstacle(bool on) override { emu_->set_obstacle(on); }
  std::uint64_t next_sequence() const override { return emu_->next_sequence(); }
  std::vector<SentRecord> sent_since(std::uint64_t seq) const override {
    std::vector<SentRecord> out;
    for (const auto& t : emu_->sent_since(seq)) {
      out.push_back(SentRecord{t.sequence, t.scan_counter, t.obstacle, t.last_byte_ns});
    }
    return out;
  }
  void start() override {
    thread_ = std::thread([this] { emu_->run(stop_); });
  }
  void stop() override {
    stop_.store(true);
    if (thread_.joinable()) thread_.join();
  }

 private:
  std::unique_ptr<SickEmulator> emu_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

class HokuyoStepLidar final : public StepLidar {
 public:
  explicit HokuyoStepLidar(std::unique_ptr<hokuyo::HokuyoEmulator> e) : emu_(std::move(e)) {}
  ~HokuyoStepLidar() override { HokuyoStepLidar::stop(); }
  std::uint16_t port() const override { return emu_->port(); }
  void set_obstacle(bool on) override { emu_->set_obstacle(on); }
  std::uint64_t next_sequence() const override { return emu_->next_sequence(); }
  std::vector<SentRecord> sent_since(std::uint64_t seq) const override {
    std::vector<SentRecord> out;
    for (const auto& t : emu_->sent_since(seq)) {
      out.push_back(SentRecord{t.sequence, t.stamp_ms, t.obstacle, t.last_byte_ns});
    }
    return out;
  }
  void start() override { emu_->start(); }
  void stop() override { emu_->stop(); }

 private:
  std::unique_ptr<hokuyo::HokuyoEmulator> emu_;
};

/// The emulator of `opt.lidar` on 127.0.0.1, straight ahead of the robot at (0.3, 0, 0.2).
Expected<std::unique_ptr<StepLidar>, std::string> make_lidar(const StepOptions& opt) {
  if (opt.lidar == "hokuyo") {
    hokuyo::EmulatorOptions ho;
    ho.port = opt.port;
    ho.scenario = "static_only";
    ho.mount = sim::LidarMount{0.3, 0.0, 0.2, 0.0};
    ho.seed = opt.seed;
    auto e = hokuyo::HokuyoEmulator::create(ho);
    if (!e) return Unexpected{e.error()};
    return std::unique_ptr<StepLidar>(new HokuyoStepLidar(std::move(*e)));
  }
  SickEmulatorOptions eo;
  eo.port = opt.port;
  eo.scenario = "static_only";
  eo.mount = drivers::SensorMount{0.3, 0.0, 0.2, 0.0};
  eo.rate_hz = opt.rate_hz;
  eo.seed = opt.seed;
  auto e = SickEmulator::create(eo);
  if (!e) return Unexpected{e.error()};
  return std::unique_ptr<StepLidar>(new SickStepLidar(std::move(*e)));
}

enum class State { kWaitRun, kDelay, kWaitStop, kHold };

struct Output {
  std::vector<Series> series;
  nlohmann::json json;
};

std::string csv_of(const std::vector<StepRecord>& steps) {
  std::ostringstream o;
  o << "step,set_ns,t0_ns,scan_counter,stop_taken_ns,latency_ms,missed,fail_open,reason";
  for (const Stage s : kStages) o << ',' << stage_name(s) << "_ms";
  o << ",last_byte->received_ms\n";
  for (const StepRecord& r : steps) {
    o << r.index << ',' << r.set_ns << ',' << r.t0_ns << ',' << r.scan_counter << ','
      << r.stop_taken_ns << ',' << (r.missed ? std::string() : format_ms(r.latency_ns())) << ','
      << (r.missed ? 1 : 0) << ',' << r.fail_open << ',' << r.reason;
    for (const Stage s : kStages) {
      o << ',';
      if (!r.missed) {
        if (const auto d = stage_duration(r.stamps, s)) o << format_ms(*d);
      }
    }
    o << ',';
    if (!r.missed && r.stamps.received_ns != 0) o << format_ms(r.stamps.received_ns - r.t0_ns);
    o << '\n';
  }
  return o.str();
}

/// The step latency, then its breakdown by the STOP's stamps.
std::vector<Series> step_series(const std::vector<StepRecord>& steps) {
  std::vector<Series> out;
  Series total{"last_byte->taken", "step latency", {}};
  Series wire{"last_byte->received", "socket receive", {}};
  for (const StepRecord& r : steps) {
    if (r.missed) continue;
    total.values_ns.push_back(r.latency_ns());
    if (r.stamps.received_ns != 0) wire.values_ns.push_back(r.stamps.received_ns - r.t0_ns);
  }
  Series can{"last_byte->CAN_stop", "CAN STOP frame", {}};
  for (const StepRecord& r : steps) {
    if (!r.missed && r.can_stop_ns != 0) can.values_ns.push_back(r.can_stop_ns - r.t0_ns);
  }
  out.push_back(std::move(total));
  if (!can.values_ns.empty()) out.push_back(std::move(can));
  out.push_back(std::move(wire));
  for (const Stage s : {Stage::kDriver, Stage::kWaitFusion, Stage::kCycle, Stage::kDecide,
                        Stage::kPublish, Stage::kDds, Stage::kSweepTransport}) {
    Series x{std::string(stage_name(s)), std::string(stage_label(s)), {}};
    for (const StepRecord& r : steps) {
      if (r.missed) continue;
      if (const auto d = stage_duration(r.stamps, s)) x.values_ns.push_back(*d);
    }
    out.push_back(std::move(x));
  }
  return out;
}

}  // namespace

double lidar_rate_hz(const StepOptions& o) {
  return o.lidar == "hokuyo" ? 40.0 : o.rate_hz;  // the UTM-30LX-EW turns at 2400 rpm
}

std::string step_config(const StepOptions& o, int domain, std::uint16_t port, int cpus) {
  std::ostringstream c;
  const std::string rt_cpu = "[0]";  // the hog takes the last CPU
  c << "# Generated by safetrack-latency step: one emulated SICK TiM straight ahead, robot\n"
    << "# standing; short holds so that steps follow each other quickly.\n"
    << "robot_id: " << o.robot_id << "\n"
    << "dds: {domain_id: " << domain << "}\n"
    << "realtime: {lock_memory: " << (o.rt ? "true" : "false") << "}\n"
    << "robot: {mobile: false}\n"
    << "inputs: {odometry: {enabled: false}}\n"
    << "sensors:\n"
    << "  - name: front\n    type: " << o.lidar << "\n    rate_hz: " << lidar_rate_hz(o) << "\n"
    << "    mount: {x_m: 0.3, y_m: 0.0, z_m: 0.2, yaw_deg: 0}\n";
  if (o.lidar == "hokuyo") {
    c << "    hokuyo: {host: 127.0.0.1, port: " << port << ", backoff_max_s: 0.5}\n";
  } else {
    c << "    sick: {host: 127.0.0.1, port: " << port
      << ", protocol: cola_b, family: tim, max_beams: 811, reconnect_max_s: 0.5}\n";
  }
  if (o.rt) {
    c << "    thread: {policy: fifo, priority: 80" << (cpus > 1 ? ", cpus: " + rt_cpu : "")
      << "}\n";
  }
  c << "fusion:\n"
    << "  aggregate_scans: 1\n"
    << "  tracking: {coast_max_s: 0.1}\n";
  if (o.rt) {
    c << "  thread: {policy: fifo, priority: 70" << (cpus > 1 ? ", cpus: " + rt_cpu : "") << "}\n";
  }
  c << "safety:\n"
    << "  decision: {release_hold_s: " << o.release_hold_s;
  if (o.reaction_time_s > 0.0) c << ", reaction_time_s: " << o.reaction_time_s;
  c << "}\n";
  if (!o.can_interface.empty()) {
    c << "  can: {enabled: true, interface: " << o.can_interface << "}\n";
  }
  return c.str();
}

int run_step(const StepOptions& opt, const std::atomic<bool>& stop,
             std::vector<StepRecord>* steps_out) {
  if (opt.rt && geteuid() != 0) {
    std::fprintf(stderr, "safetrack-latency: --rt needs root (SCHED_FIFO); skipped\n");
    return kExitSkip;
  }
  // DDS on this host only, for us and the daemon we start (before any thread exists).
  if (std::getenv("CYCLONEDDS_URI") == nullptr) setenv("CYCLONEDDS_URI", kLoopbackDds, 1);
  const int cpus = static_cast<int>(std::max(1L, sysconf(_SC_NPROCESSORS_ONLN)));
  Child hog;
  if (opt.cpu_hog) {
    if (!hog.start_hog(cpus - 1)) {
      std::fprintf(stderr, "safetrack-latency: could not start the CPU hog\n");
      return kExitError;
    }
  }
  const int domain = opt.domain >= 0 ? opt.domain : (opt.spawn ? 1 + getpid() % 99 : 0);

  auto emu_r = make_lidar(opt);
  if (!emu_r) {
    std::fprintf(stderr, "safetrack-latency: emulator: %s\n", emu_r.error().c_str());
    return kExitError;
  }
  std::unique_ptr<StepLidar> emu = std::move(emu_r.value());
  if (opt.rt) set_fifo(60);  // inherited by the emulator's thread
  emu->start();

  // The daemon.
  std::string work = opt.work_dir;
  if (work.empty()) {
    char tmpl[] = "/tmp/safetrack-latency-XXXXXX";
    if (mkdtemp(tmpl) == nullptr) {
      std::fprintf(stderr, "safetrack-latency: mkdtemp: %s\n", std::strerror(errno));
      return kExitError;
    }
    work = tmpl;
  } else {
    fs::create_directories(work);
  }
  const std::string log = work + "/safetrackd.log";
  const std::string daemon = find_daemon(opt.daemon_path);
  Child daemon_child;
  if (opt.spawn) {
    const std::string cfg = work + "/safetrack-latency.yaml";
    const std::string err = write_text_file(cfg, step_config(opt, domain, emu->port(), cpus));
    if (!err.empty()) {
      std::fprintf(stderr, "safetrack-latency: %s\n", err.c_str());
      return kExitError;
    }
    if (!daemon_child.start(daemon, {"--config", cfg}, log)) {
      std::fprintf(stderr, "safetrack-latency: cannot start %s\n", daemon.c_str());
      return kExitError;
    }
    if (opt.progress) {
      std::fprintf(stderr,
                   "safetrack-latency: %s on the emulator at 127.0.0.1:%u, domain %d, work "
                   "dir %s\n",
                   daemon.c_str(), emu->port(), domain, work.c_str());
    }
  } else if (opt.progress) {
    std::fprintf(stderr,
                 "safetrack-latency: emulator on 127.0.0.1:%u; attach a daemon whose SICK "
                 "sensor points there (robot %s, domain %d)\n",
                 emu->port(), opt.robot_id.c_str(), domain);
  }
  if (opt.rt) set_fifo(50);  // the subscriber: above the hog, below the daemon

  auto ctx = dds::DdsContext::create(
      dds::DdsContextOptions::for_domain(static_cast<std::uint32_t>(domain)));
  if (!ctx) {
    std::fprintf(stderr, "safetrack-latency: %s\n", ctx.error().message.c_str());
    return kExitError;
  }
  dds::ReaderOptions ro;
  ro.robot_id = opt.robot_id;
  ro.deadline = std::chrono::nanoseconds{0};
  ro.history_depth = 64;
  auto reader = dds::Reader<dds::SafetyCommandTopic>::create(*ctx, ro);
  if (!reader) {
    std::fprintf(stderr, "safetrack-latency: %s\n", reader.error().message.c_str());
    return kExitError;
  }

  CanListener can;
  const bool with_can = !opt.can_interface.empty();
  if (with_can) {
    const std::string err = can.start(opt.can_interface, 0x0A0, 0x5354);
    if (!err.empty()) {
      std::fprintf(stderr, "safetrack-latency: %s\n", err.c_str());
      return kExitError;
    }
  }
  std::size_t can_cursor = 0;
  int can_missed = 0, can_fail_open = 0;

  std::mt19937_64 rng(opt.seed);
  const auto period_ns = static_cast<std::int64_t>(1e9 / lidar_rate_hz(opt));
  std::uniform_int_distribution<std::int64_t> delay(0, period_ns);
  const std::int64_t start = mono_now_ns();
  std::vector<StepRecord> steps;
  steps.reserve(static_cast<std::size_t>(std::max(0, opt.steps)));
  State state = State::kWaitRun;
  bool first_run = false;
  std::int64_t state_since = start, set_at = 0, hold_until = 0, removed_ns = start;
  std::uint64_t seq_at_set = 0;
  StepRecord cur;
  int missed = 0, fail_open = 0;
  std::size_t commands = 0;
  std::string error;
  dds::SafetyCommandData cmd;
  struct EarlyStop {
    std::int64_t taken_ns{0};
    std::string reason;
    Stamps stamps;
  } early;  ///< an obstacle STOP taken while the step's t0 was not known yet

  while (!stop.load() && error.empty() && static_cast<int>(steps.size()) < opt.steps) {
    if (opt.spawn && !daemon_child.running()) {
      error = "the daemon exited (status " + std::to_string(daemon_child.exit_status()) +
              "); its log:\n" + tail_of(log, 3000);
      break;
    }
    // t0 of the current step: the last-byte time of the first telegram that shows the obstacle.
    const auto find_t0 = [&] {
      if (state != State::kWaitStop || cur.t0_ns != 0) return;
      for (const auto& t : emu->sent_since(seq_at_set)) {
        if (!t.obstacle) continue;
        if (t.last_byte_ns != 0) {
          cur.t0_ns = t.last_byte_ns;
          cur.scan_counter = t.counter;
        }
        break;
      }
    };
    find_t0();
    bool any = false;
    for (;;) {
      auto r = reader->try_take_next(cmd);
      const std::int64_t taken = mono_now_ns();
      if (!r) {
        if (r.error().code == dds::DdsErrc::kTake) error = r.error().message;
        break;
      }
      if (*r == dds::TakeResult::kNoData) break;
      any = true;
      ++commands;
      const bool is_stop = cmd.command == dds::SafetyCommandKind::kProtectiveStop;
      switch (state) {
        case State::kWaitRun:
          // A RUN decided after the obstacle went (the transient-local one from before we
          // joined is older than `start`).
          if (cmd.command == dds::SafetyCommandKind::kRun && cmd.stamp_ns > removed_ns) {
            if (!steps.empty() && steps.back().run_taken_ns == 0) steps.back().run_taken_ns = taken;
            first_run = true;
            state = State::kDelay;
            set_at = taken + delay(rng);
            state_since = taken;
          }
          break;
        case State::kDelay:
          break;
        case State::kWaitStop:
          // An obstacle STOP taken before t0 is known (before this loop looked it up, or before
          // the emulator's thread stamped the telegram just after its write returned) is kept
          // as a candidate and judged once t0 is known, so that it is not passed over for the
          // next cycle's.
          if (is_stop && cur.t0_ns == 0 && early.taken_ns == 0 &&
              (cmd.reason == dds::SafetyReason::kTrack ||
               cmd.reason == dds::SafetyReason::kStationaryObstacle)) {
            early = {taken, std::string(dds::to_string(cmd.reason)), to_stamps(cmd.latency, taken)};
          }
          // The obstacle's STOP: one for its track or as a stationary obstacle. A STOP for
          // another reason (latency exceeded, a stale sensor) is counted, not taken for it.
          if (is_stop && cur.t0_ns != 0 && taken > cur.t0_ns &&
              cmd.reason != dds::SafetyReason::kTrack &&
              cmd.reason != dds::SafetyReason::kStationaryObstacle) {
            ++cur.other_stops;
          } else if (is_stop && cur.t0_ns != 0 && taken > cur.t0_ns) {
            cur.stop_taken_ns = taken;
            cur.reason = std::string(dds::to_string(cmd.reason));
            cur.stamps = to_stamps(cmd.latency, taken);
            state = State::kHold;
            hold_until = taken + static_cast<std::int64_t>(opt.hold_s * 1e9);
          }
          break;
        case State::kHold:
          ++cur.commands_during_hold;
          if (!is_stop) {
            ++cur.fail_open;
            std::fprintf(stderr,
                         "safetrack-latency: FAIL-OPEN at step %d: %s (reason %s) while the "
                         "obstacle is in view\n",
                         cur.index, std::string(dds::to_string(cmd.command)).c_str(),
                         std::string(dds::to_string(cmd.reason)).c_str());
          }
          break;
      }
    }
    if (with_can) {
      for (const auto& f : can.since(can_cursor)) {
        ++can_cursor;
        const bool active = (state == State::kWaitStop || state == State::kHold) && cur.t0_ns != 0;
        if (!f.valid || !active || f.ns <= cur.t0_ns) continue;
        if (f.command == dds::SafetyCommandKind::kProtectiveStop) {
          if (cur.can_stop_ns == 0) cur.can_stop_ns = f.ns;
        } else if (cur.can_stop_ns != 0) {
          ++cur.can_fail_open;
          std::fprintf(stderr, "safetrack-latency: FAIL-OPEN on CAN at step %d: %s frame\n",
                       cur.index, std::string(dds::to_string(f.command)).c_str());
        }
      }
    }
    const std::int64_t now = mono_now_ns();
    switch (state) {
      case State::kWaitRun:
        if (now - state_since >
            static_cast<std::int64_t>((first_run ? opt.release_timeout_s : opt.startup_timeout_s) *
                                      1e9)) {
          error = first_run ? "no RUN within --release-timeout-s after the obstacle vanished"
                            : "no RUN command within --startup-timeout-s (is the daemon "
                              "running on the emulator, robot " +
                                  opt.robot_id + ", domain " + std::to_string(domain) + "?)";
          if (opt.spawn) error += "; daemon log:\n" + tail_of(log, 3000);
        }
        break;
      case State::kDelay:
        if (now >= set_at) {
          cur = StepRecord{};
          early = {};
          cur.index = static_cast<int>(steps.size());
          seq_at_set = emu->next_sequence();
          emu->set_obstacle(true);
          cur.set_ns = mono_now_ns();
          state = State::kWaitStop;
          state_since = cur.set_ns;
        }
        break;
      case State::kWaitStop: {
        find_t0();
        if (cur.t0_ns != 0 && early.taken_ns != 0) {
          if (early.taken_ns > cur.t0_ns) {  // after the telegram: the step's STOP
            cur.stop_taken_ns = early.taken_ns;
            cur.reason = early.reason;
            cur.stamps = early.stamps;
            state = State::kHold;
            hold_until = early.taken_ns + static_cast<std::int64_t>(opt.hold_s * 1e9);
          }
          early = {};
          if (state == State::kHold) break;
        }
        const std::int64_t since = cur.t0_ns != 0 ? cur.t0_ns : cur.set_ns;
        if (now - since > static_cast<std::int64_t>(opt.miss_timeout_s * 1e9)) {
          cur.missed = true;
          ++missed;
          std::fprintf(stderr, "safetrack-latency: MISSED step %d: no STOP within %.1f s\n",
                       cur.index, opt.miss_timeout_s);
          emu->set_obstacle(false);
          removed_ns = mono_now_ns();
          cur.removed_ns = removed_ns;
          steps.push_back(cur);
          state = State::kWaitRun;
          state_since = removed_ns;
        }
        break;
      }
      case State::kHold:
        if (now >= hold_until) {
          emu->set_obstacle(false);
          removed_ns = mono_now_ns();
          cur.removed_ns = removed_ns;
          fail_open += cur.fail_open;
          can_fail_open += cur.can_fail_open;
          if (with_can && cur.can_stop_ns == 0) {
            ++can_missed;
            std::fprintf(stderr, "safetrack-latency: step %d: no STOP frame on %s\n", cur.index,
                         opt.can_interface.c_str());
          }
          steps.push_back(cur);
          state = State::kWaitRun;
          state_since = removed_ns;
          if (opt.progress && (steps.size() % 50 == 0 || steps.size() == 1)) {
            std::vector<std::int64_t> lat;
            for (const auto& s : steps) {
              if (!s.missed) lat.push_back(s.latency_ns());
            }
            const Summary sm = summarize(lat);
            std::fprintf(stderr, "step %zu/%d: p50 %s ms, max %s ms, missed %d, fail-open %d\n",
                         steps.size(), opt.steps, format_ms(sm.p50_ns).c_str(),
                         format_ms(sm.max_ns).c_str(), missed, fail_open);
          }
        }
        break;
    }
    if (!any) std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  emu->set_obstacle(false);
  const double elapsed_s = 1e-9 * static_cast<double>(mono_now_ns() - start);
  int daemon_status = 0;
  if (opt.spawn) daemon_status = daemon_child.terminate();
  emu->stop();
  can.stop();
  hog.terminate();

  if (steps_out != nullptr) *steps_out = steps;
  const std::vector<Series> series = step_series(steps);
  std::printf("safetrack-latency step: %zu steps in %.1f s (%s), missed %d, fail-open %d\n",
              steps.size(), elapsed_s, daemon.c_str(), missed, fail_open);
  std::printf("%s", format_table(series, true).c_str());
  std::fflush(stdout);

  int rc = kExitOk;
  if (!opt.json_path.empty()) {
    nlohmann::json j;
    j["mode"] = "step";
    j["daemon"] = opt.spawn ? daemon : "(attached)";
    j["rate_hz"] = opt.rate_hz;
    j["cpu_hog"] = opt.cpu_hog;
    j["rt"] = opt.rt;
    j["steps_requested"] = opt.steps;
    j["steps"] = steps.size();
    j["missed"] = missed;
    j["fail_open"] = fail_open;
    if (with_can) {
      j["can_interface"] = opt.can_interface;
      j["can_missed"] = can_missed;
      j["can_fail_open"] = can_fail_open;
    }
    j["commands_taken"] = commands;
    j["elapsed_s"] = elapsed_s;
    for (const Series& s : series) {
      nlohmann::json x = summary_json(summarize(s.values_ns));
      x["label"] = s.label;
      j["summary"][s.name] = x;
    }
    nlohmann::json per = nlohmann::json::array();
    for (const StepRecord& r : steps) {
      nlohmann::json x;
      x["step"] = r.index;
      x["set_ns"] = r.set_ns;
      x["t0_ns"] = r.t0_ns;
      x["scan_counter"] = r.scan_counter;
      x["missed"] = r.missed;
      x["fail_open"] = r.fail_open;
      x["other_stops"] = r.other_stops;
      if (r.can_stop_ns != 0) {
        x["can_stop_ns"] = r.can_stop_ns;
        x["can_latency_ms"] = static_cast<double>(r.can_stop_ns - r.t0_ns) * 1e-6;
      }
      if (r.can_fail_open != 0) x["can_fail_open"] = r.can_fail_open;
      x["removed_ns"] = r.removed_ns;
      if (r.run_taken_ns != 0) {
        x["release_ms"] = static_cast<double>(r.run_taken_ns - r.removed_ns) * 1e-6;
      }
      if (!r.missed) {
        x["stop_taken_ns"] = r.stop_taken_ns;
        x["latency_ms"] = static_cast<double>(r.latency_ns()) * 1e-6;
        x["reason"] = r.reason;
        for (const Stage s : kStages) {
          if (const auto d = stage_duration(r.stamps, s)) {
            x["stages_ms"][std::string(stage_name(s))] = static_cast<double>(*d) * 1e-6;
          }
        }
      }
      per.push_back(x);
    }
    j["per_step"] = per;
    const std::string err = write_text_file(opt.json_path, j.dump(1) + "\n");
    if (!err.empty()) {
      std::fprintf(stderr, "safetrack-latency: %s\n", err.c_str());
      rc = kExitError;
    }
  }
  if (!opt.csv_path.empty()) {
    const std::string err = write_text_file(opt.csv_path, csv_of(steps));
    if (!err.empty()) {
      std::fprintf(stderr, "safetrack-latency: %s\n", err.c_str());
      rc = kExitError;
    }
  }
  if (!opt.svg_path.empty()) {
    char title[200];
    std::snprintf(title, sizeof title,
                  "safetrack-latency step: last byte of the first telegram showing the obstacle "
                  "-> PROTECTIVE_STOP taken (%zu steps%s%s)",
                  steps.size(), opt.cpu_hog ? ", CPU hog" : "", opt.rt ? ", SCHED_FIFO" : "");
    const std::string err = write_text_file(opt.svg_path, render_svg(series, title));
    if (!err.empty()) {
      std::fprintf(stderr, "safetrack-latency: %s\n", err.c_str());
      rc = kExitError;
    }
  }
  if (!error.empty()) {
    std::fprintf(stderr, "safetrack-latency: %s\n", error.c_str());
    return kExitError;
  }
  if (opt.spawn && !(WIFEXITED(daemon_status) && WEXITSTATUS(daemon_status) == 0)) {
    std::fprintf(stderr, "safetrack-latency: the daemon did not stop cleanly (status %d)\n",
                 daemon_status);
  }
  if (opt.work_dir.empty() && !opt.keep_work_dir && rc == kExitOk) {
    std::error_code ec;
    fs::remove_all(work, ec);
  } else if (opt.progress) {
    std::fprintf(stderr, "safetrack-latency: config and daemon log in %s\n", work.c_str());
  }
  if (with_can) {
    std::printf("CAN (%s): %d steps without a STOP frame, %d fail-open frames\n",
                opt.can_interface.c_str(), can_missed, can_fail_open);
  }
  if (missed > 0 || fail_open > 0 || can_missed > 0 || can_fail_open > 0) return kExitFailed;
  if (static_cast<int>(steps.size()) < opt.steps) return kExitError;  // interrupted
  return rc;
}

}  // namespace safetrack::tools::latency
