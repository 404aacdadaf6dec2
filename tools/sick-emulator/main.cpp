// safetrack-sick-emulator: a SICK TiM/LMS lidar on 127.0.0.1 (see sick_emulator.hpp).
// Prints the listening port as the first line of stdout, then serves until SIGTERM/SIGINT or
// --duration-s.
//
//   safetrack-sick-emulator --port 0 --scenario walk_around --mount 0.3,0,0.2,0 --beams 811
//       --fov-deg 270 --rate-hz 15 --model tim [--cola-a] [--split-writes] [--corrupt-every N]
//       [--disconnect-after-s S [--disconnect-count N]] [--stall-after-s S] [--wrong-answers]
//       [--reject-login] [--ident NAME] [--blinded] [--near-field-blocked]
//       [--device-status B [--device-status-first B]] [--duration-s S]
#include <csignal>
#include <cstdio>
#include <ctime>
#include <map>
#include <numbers>
#include <sstream>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>

#include "sick_emulator.hpp"

namespace {
std::atomic<bool> g_stop{false};
extern "C" void on_signal(int /*sig*/) {
  g_stop.store(true);
}
}  // namespace

int main(int argc, char** argv) {
  using safetrack::tools::EmulatedModel;
  safetrack::tools::SickEmulatorOptions o;
  CLI::App app{"SICK TiM/LMS lidar emulator (CoLa-B / CoLa-A over TCP on 127.0.0.1)"};
  int port = 2112;
  bool cola_a = false;
  std::string mount = "0.3,0,0.2,0";
  std::string model = "tim";
  app.add_option("--port", port, "TCP port; 0 = ephemeral (printed on stdout)")
      ->capture_default_str();
  app.add_flag("--cola-a", cola_a, "speak CoLa-A (ASCII) instead of CoLa-B");
  app.add_option("--scenario", o.scenario, "simulated world")->capture_default_str();
  app.add_option("--mount", mount, "sensor pose x,y,z,yaw_deg in the robot base frame")
      ->capture_default_str();
  app.add_option("--beams", o.beams, "beams per scan")->capture_default_str();
  app.add_option("--fov-deg", o.fov_deg, "field of view [deg]")->capture_default_str();
  app.add_option("--rate-hz", o.rate_hz, "scan rate [Hz]")->capture_default_str();
  app.add_option("--model", model, "tim | lms1xx | lms5xx (channel layout)")->capture_default_str();
  app.add_option("--scale-factor", o.scale_factor, "DIST scale factor the device reports")
      ->capture_default_str();
  app.add_option("--max-range-m", o.max_range_m, "maximum range [m]")->capture_default_str();
  app.add_option("--noise-m", o.range_noise_m, "range noise sigma [m]")->capture_default_str();
  app.add_option("--seed", o.seed, "random seed")->capture_default_str();
  app.add_option("--device-name", o.device_name, "send a name block with this text");
  app.add_option("--clock-start-us", o.clock_start_us, "device clock at start [us]")
      ->capture_default_str();
  app.add_option("--clock-drift-ppm", o.clock_drift_ppm, "device clock rate error [ppm]");
  app.add_option("--latency-jitter-ms", o.latency_jitter_s, "extra send delay U(0, J) [ms]");
  app.add_flag("--split-writes", o.split_writes, "write every telegram in three pieces");
  app.add_option("--corrupt-every", o.corrupt_every, "corrupt every Nth scan (0 = never)");
  app.add_option("--disconnect-after-s", o.disconnect_after_s,
                 "drop the first streaming client after S seconds, then accept a reconnect");
  app.add_option("--stall-after-s", o.stall_after_s,
                 "the first streaming session goes silent after S seconds");
  app.add_flag("--wrong-answers", o.wrong_answers, "answer the login with sFA");
  app.add_flag("--reject-login", o.reject_login, "answer the login with sAN SetAccessMode 00");
  app.add_option("--disconnect-count", o.disconnect_count,
                 "drop this many streaming sessions, each after --disconnect-after-s")
      ->capture_default_str();
  app.add_option("--ident", o.ident, "name answered to sRN DeviceIdent (default: the model's)");
  app.add_flag("--blinded", o.blinded, "no beam has an echo (covered or dazzled lens)");
  app.add_flag("--near-field-blocked", o.near_field_blocked, "every beam returns at 30 mm");
  int status0 = 0;
  int status1 = 0;
  app.add_option("--device-status", status1,
                 "second device status byte of every scan: 1 error, 2 contamination warning, "
                 "4 contamination error")
      ->check(CLI::Range(0, 255));
  app.add_option("--device-status-first", status0, "first device status byte (1 = laser off)")
      ->check(CLI::Range(0, 255));
  app.add_option("--duration-s", o.duration_s, "exit after S seconds (0 = run until a signal)");
  std::vector<double> target;
  app.add_option("--moving-target", target,
                 "X0,Y0,X1,Y1,SPEED: a 0.4 m cylinder walking from device (X0, Y0) to (X1, Y1) "
                 "and back at SPEED m/s, at (X0, Y0) at --moving-target-origin-ns")
      ->delimiter(',')
      ->expected(5);
  app.add_option(
      "--moving-target-origin-ns", o.moving_target.origin_ns,
      "host CLOCK_MONOTONIC ns at which the moving target is at (X0, Y0) (default: now)");
  CLI11_PARSE(app, argc, argv);

  if (port < 0 || port > 65535) {
    std::fprintf(stderr, "safetrack-sick-emulator: --port must be 0..65535\n");
    return 2;
  }
  o.port = static_cast<std::uint16_t>(port);
  o.device_status = {static_cast<std::uint8_t>(status0), static_cast<std::uint8_t>(status1)};
  o.encoding = cola_a ? safetrack::drivers::sick::Encoding::kColaA
                      : safetrack::drivers::sick::Encoding::kColaB;
  o.latency_jitter_s *= 1e-3;
  const std::map<std::string, EmulatedModel> models{{"tim", EmulatedModel::kTim},
                                                    {"lms1xx", EmulatedModel::kLms1xx},
                                                    {"lms5xx", EmulatedModel::kLms5xx}};
  const auto m = models.find(model);
  if (m == models.end()) {
    std::fprintf(stderr, "safetrack-sick-emulator: --model must be tim, lms1xx or lms5xx\n");
    return 2;
  }
  o.model = m->second;
  if (!target.empty()) {
    if (!(target[4] > 0.0)) {
      std::fprintf(stderr, "safetrack-sick-emulator: --moving-target needs SPEED > 0\n");
      return 2;
    }
    o.moving_target.enabled = true;
    o.moving_target.x0_m = target[0];
    o.moving_target.y0_m = target[1];
    o.moving_target.x1_m = target[2];
    o.moving_target.y1_m = target[3];
    o.moving_target.speed_mps = target[4];
    if (o.moving_target.origin_ns == 0) {
      timespec ts{};
      clock_gettime(CLOCK_MONOTONIC, &ts);
      o.moving_target.origin_ns = ts.tv_sec * 1'000'000'000LL + ts.tv_nsec;
    }
  }
  {
    std::stringstream ss(mount);
    double v[4] = {0, 0, 0, 0};
    char comma = ',';
    if (!(ss >> v[0] >> comma >> v[1] >> comma >> v[2] >> comma >> v[3])) {
      std::fprintf(stderr, "safetrack-sick-emulator: --mount takes x,y,z,yaw_deg\n");
      return 2;
    }
    o.mount = safetrack::drivers::SensorMount{v[0], v[1], v[2], v[3] * std::numbers::pi / 180.0};
  }

  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGTERM, &sa, nullptr);
  sigaction(SIGINT, &sa, nullptr);
  std::signal(SIGPIPE, SIG_IGN);

  auto emu = safetrack::tools::SickEmulator::create(o);
  if (!emu) {
    std::fprintf(stderr, "safetrack-sick-emulator: %s\n", emu.error().c_str());
    return 1;
  }
  std::printf("%u\n", static_cast<unsigned>((*emu)->port()));
  std::fflush(stdout);
  (*emu)->run(g_stop);
  const auto st = (*emu)->stats();
  std::fprintf(stderr,
               "safetrack-sick-emulator: %llu connections, %llu requests, %llu scans sent, "
               "%llu scans written, %llu corrupted, %llu error answers\n",
               static_cast<unsigned long long>(st.connections),
               static_cast<unsigned long long>(st.requests),
               static_cast<unsigned long long>(st.scans_sent),
               static_cast<unsigned long long>(st.scans_written),
               static_cast<unsigned long long>(st.corrupted),
               static_cast<unsigned long long>(st.error_answers));
  return 0;
}
