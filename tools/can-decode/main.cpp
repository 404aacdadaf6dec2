// safetrack-can-decode: decodes and checks safetrack's CAN safety frames (docs/CAN.md), from a
// `candump -L` log file or live from a SocketCAN interface. One line per frame, then a summary.
//
//   safetrack-can-decode --log FILE|-  [options]
//   safetrack-can-decode --interface can0 [--duration-s S] [--count N] [options]
//
// Checks: CRC (with the data ids), field ranges, alive counter sequence, gaps between safety
// frames within [--min-gap-ms, --max-gap-ms], CAN error frames, at least --min-frames frames.
// Exit codes: 0 = no error; 1 = at least one protocol, timing or bus error; 2 = usage, file or
// socket error.
#include <CLI/CLI.hpp>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <string>

#include "analyzer.hpp"
#include "safetrack/ipc/can/can_socket.hpp"

namespace {

namespace can = safetrack::ipc::can;
using safetrack::tools::can_decode::Analyzer;
using safetrack::tools::can_decode::AnalyzerOptions;

constexpr int kExitOk = 0;
constexpr int kExitProtocolError = 1;
constexpr int kExitUsage = 2;

std::atomic<bool> g_stop{false};

extern "C" void on_signal(int /*signal*/) {
  g_stop.store(true);
}

void install_signal_handlers() {
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  std::signal(SIGPIPE, SIG_IGN);
}

int read_log(std::istream& in, Analyzer& analyzer) {
  std::string line;
  std::size_t line_no = 0;
  while (std::getline(in, line)) analyzer.on_log_line(line, ++line_no);
  return 0;
}

int read_interface(const std::string& name, Analyzer& analyzer, double duration_s,
                   std::uint64_t count) {
  can::CanSocketOptions o;
  o.receive_data_frames = true;
  o.receive_error_frames = true;
  o.sndbuf_bytes = -1;
  o.nonblocking = true;
  o.kernel_timestamps = true;
  auto socket = can::CanSocket::open(name, o);
  if (!socket) {
    std::fprintf(stderr, "safetrack-can-decode: %s: %s\n",
                 std::string(can::to_string(socket.error().code)).c_str(),
                 socket.error().message.c_str());
    return kExitUsage;
  }
  const auto start = std::chrono::steady_clock::now();
  std::uint64_t frames = 0;
  while (!g_stop.load()) {
    if (duration_s > 0 &&
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() >=
            duration_s) {
      break;
    }
    can::CanFrame f;
    std::int64_t stamp = 0;
    const int err = socket->receive(f, 100, &stamp);
    if (err == EAGAIN || err == EINTR) continue;
    if (err != 0) {
      std::fprintf(stderr, "safetrack-can-decode: receive on %s failed: errno %d\n", name.c_str(),
                   err);
      return kExitUsage;
    }
    analyzer.on_frame(stamp, name, f);
    if (count > 0 && ++frames >= count) break;
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Decodes and checks safetrack CAN safety frames (docs/CAN.md)",
               "safetrack-can-decode"};
  std::string log_path;
  std::string interface;
  double duration_s = 0.0;
  std::uint64_t count = 0;
  std::uint64_t min_frames = 1;
  bool quiet = false;
  AnalyzerOptions options;
  double max_gap_ms = -1.0;
  unsigned max_lost = options.max_lost;
  auto* src = app.add_option_group("source", "where the frames come from");
  src->add_option("--log", log_path, "candump -L log file ('-' = standard input)");
  src->add_option("--interface", interface, "SocketCAN interface to listen on");
  src->require_option(1);
  app.add_option("--duration-s", duration_s, "live: stop after this long [s] (0 = until signal)");
  app.add_option("--count", count, "live: stop after this many frames (0 = no limit)");
  app.add_option("--safety-id", options.safety_id, "CAN id of the safety frame (0x.. accepted)")
      ->capture_default_str();
  app.add_option("--status-id", options.status_id, "CAN id of the status frame")
      ->capture_default_str();
  app.add_option("--safety-data-id", options.safety_data_id, "data id of the safety frame CRC")
      ->capture_default_str();
  app.add_option("--status-data-id", options.status_data_id, "data id of the status frame CRC")
      ->capture_default_str();
  app.add_option("--period-ms", options.period_ms, "nominal send period [ms]")
      ->capture_default_str();
  app.add_option("--max-gap-ms", max_gap_ms,
                 "largest allowed gap between safety frames [ms] (default 3 periods: the "
                 "recommended receiver timeout)");
  app.add_option("--min-gap-ms", options.min_gap_ms,
                 "smallest allowed gap between safety frames [ms] (0 = not checked)")
      ->capture_default_str();
  app.add_option("--max-lost", max_lost,
                 "receiver's loss tolerance: a larger counter jump is a wrong sequence")
      ->check(CLI::Range(0U, 14U))
      ->capture_default_str();
  app.add_option("--min-frames", min_frames, "fewer safety frames than this is an error")
      ->capture_default_str();
  app.add_flag("--quiet", quiet, "print the summary only");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? kExitOk : kExitUsage;
  }
  options.max_gap_ms = max_gap_ms > 0 ? max_gap_ms : 3.0 * options.period_ms;
  options.max_lost = static_cast<std::uint8_t>(max_lost);
  options.print_frames = !quiet;
  options.min_frames = min_frames;
  install_signal_handlers();

  Analyzer analyzer(options, stdout);
  int rc = 0;
  if (!log_path.empty()) {
    if (log_path == "-") {
      rc = read_log(std::cin, analyzer);
    } else {
      std::ifstream in(log_path);
      if (!in) {
        std::fprintf(stderr, "safetrack-can-decode: cannot open %s\n", log_path.c_str());
        return kExitUsage;
      }
      rc = read_log(in, analyzer);
    }
  } else {
    rc = read_interface(interface, analyzer, duration_s, count);
  }
  if (rc != 0) return rc;

  std::printf("%s\n", analyzer.summary_line().c_str());
  std::fflush(stdout);
  return analyzer.ok() ? kExitOk : kExitProtocolError;
}
