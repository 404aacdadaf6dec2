// safetrack-latency: the reaction time of safetrack, per pipeline stage (docs/LATENCY.md).
//
//   safetrack-latency live [--robot-id ID] [--domain N] [--duration-s S] [--json F] [--svg F]
//   safetrack-latency step [--steps N] [--daemon PATH | --no-spawn] [--cpu-hog] [--rt]
//                          [--json F] [--csv F] [--svg F]
//
// Exit codes: 0 ok; 1 (step) a missed step or a fail-open event; 2 usage, DDS, daemon or file
// error; 77 (step --rt) not root.
#include <CLI/CLI.hpp>

#include <atomic>
#include <csignal>
#include <cstdio>

#include "safetrack/tools/latency/live.hpp"
#include "safetrack/tools/latency/step.hpp"

namespace {

std::atomic<bool> g_stop{false};

extern "C" void on_signal(int /*signal*/) {
  g_stop.store(true);
}

}  // namespace

int main(int argc, char** argv) {
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  std::signal(SIGPIPE, SIG_IGN);

  namespace lat = safetrack::tools::latency;
  CLI::App app{
      "Measures safetrack's reaction time per pipeline stage (docs/LATENCY.md).\n"
      "Exit codes: 0 ok; 1 a missed step or a fail-open event (step); 2 usage, DDS, daemon or "
      "file error; 77 step --rt without root."};
  app.require_subcommand(1);

  lat::LiveOptions live;
  auto* live_cmd = app.add_subcommand(
      "live", "subscribe to safety_command, tracks and health and show the latency per stage");
  live_cmd->add_option("--robot-id", live.robot_id, "only this robot (default: every robot)");
  live_cmd->add_option("--domain", live.domain, "DDS domain id")
      ->check(CLI::Range(0, 232))
      ->capture_default_str();
  live_cmd->add_option("--duration-s", live.duration_s, "stop after S seconds (0 = on Ctrl-C)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  live_cmd->add_option("--refresh-s", live.refresh_s, "terminal refresh period")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  live_cmd->add_option("--json", live.json_path, "write the summary as JSON to FILE");
  live_cmd->add_option("--svg", live.svg_path, "write the histograms as SVG to FILE");

  lat::StepOptions step;
  bool no_spawn = false;
  auto* step_cmd = app.add_subcommand(
      "step", "the step test: an obstacle appears at random instants; time to the first STOP");
  step_cmd->add_option("--steps", step.steps, "number of steps")
      ->check(CLI::Range(1, 10000000))
      ->capture_default_str();
  step_cmd->add_option("--daemon", step.daemon_path,
                       "safetrackd to start (default: the build tree's, next to this program, "
                       "or on PATH)");
  step_cmd->add_flag("--no-spawn", no_spawn,
                     "start no daemon: attach to a running one whose SICK sensor points at "
                     "--port");
  step_cmd->add_option("--robot-id", step.robot_id, "the daemon's robot id")->capture_default_str();
  step_cmd
      ->add_option("--domain", step.domain,
                   "DDS domain id (default: one of this process's own; 0 with --no-spawn)")
      ->check(CLI::Range(0, 232));
  step_cmd->add_option("--port", step.port, "emulator TCP port (0 = ephemeral)")
      ->capture_default_str();
  step_cmd
      ->add_option("--lidar", step.lidar,
                   "the emulated lidar: sick (TiM, CoLa-B, --rate-hz) or hokuyo "
                   "(UTM-30LX-EW, SCIP 2.0, 40 Hz)")
      ->check(CLI::IsMember({"sick", "hokuyo"}))
      ->capture_default_str();
  step_cmd->add_option("--rate-hz", step.rate_hz, "the emulated TiM's scan rate [Hz]")
      ->check(CLI::Range(1.0, 100.0))
      ->capture_default_str();
  step_cmd
      ->add_option("--hold-s", step.hold_s,
                   "the obstacle stays this long after the first STOP (the fail-open window)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  step_cmd
      ->add_option("--miss-timeout-s", step.miss_timeout_s,
                   "no STOP this long after the telegram: a missed step")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  step_cmd
      ->add_option("--release-timeout-s", step.release_timeout_s,
                   "no RUN this long after the obstacle vanished: abort")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  step_cmd
      ->add_option("--startup-timeout-s", step.startup_timeout_s,
                   "no RUN this long after start: abort")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  step_cmd
      ->add_option("--release-hold-s", step.release_hold_s,
                   "safety.decision.release_hold_s of the generated config")
      ->check(CLI::Range(0.0, 60.0))
      ->capture_default_str();
  step_cmd
      ->add_option("--reaction-time-s", step.reaction_time_s,
                   "safety.decision.reaction_time_s of the generated config; 0 = the "
                   "daemon's default")
      ->check(CLI::Range(0.0, 10.0))
      ->capture_default_str();
  step_cmd->add_option("--can-interface", step.can_interface,
                       "also enable safety.can on this SocketCAN interface (e.g. vcan0) and "
                       "measure to the first STOP frame read there");
  step_cmd->add_flag("--cpu-hog", step.cpu_hog, "a busy process pinned to the last CPU");
  step_cmd->add_flag("--rt", step.rt,
                     "the daemon's sensor and fusion threads SCHED_FIFO 80/70 on CPU 0, memory "
                     "locked; this tool's threads SCHED_FIFO 60/50 (needs root)");
  step_cmd->add_option("--seed", step.seed, "random seed of the step instants")
      ->capture_default_str();
  step_cmd->add_option("--json", step.json_path, "write summary and every step as JSON to FILE");
  step_cmd->add_option("--csv", step.csv_path, "write every step as CSV to FILE");
  step_cmd->add_option("--svg", step.svg_path, "write the histograms as SVG to FILE");
  step_cmd->add_option("--work-dir", step.work_dir,
                       "directory for the generated config and the daemon log (kept)");
  step_cmd->add_flag("--keep-work-dir", step.keep_work_dir, "keep the temporary work directory");
  bool quiet = false;
  step_cmd->add_flag("--quiet", quiet, "no progress lines");
  bool print_config = false;
  step_cmd->add_flag("--print-config", print_config,
                     "print the daemon config the step test generates and exit");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  if (*live_cmd) return lat::run_live(live, g_stop);
  step.spawn = !no_spawn;
  step.progress = !quiet;
  if (print_config) {
    std::fputs(lat::step_config(step, step.domain < 0 ? 0 : step.domain, step.port, 2).c_str(),
               stdout);
    return 0;
  }
  return lat::run_step(step, g_stop);
}
