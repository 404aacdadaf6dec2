// safetrackd: loads and validates the configuration, then runs the daemon until SIGINT/SIGTERM.
// Exit codes: 0 clean stop, 1 start-up failure (named in the log), 2 configuration error (the
// config file, or the robot model and meshes it names). systemd does not restart on 2.
#include <fmt/format.h>
#include <CLI/CLI.hpp>

#include <cstdio>
#include <filesystem>
#include <iostream>
#include <new>
#include <system_error>

#include "daemon.hpp"
#include "safetrack/daemon/calibration_report.hpp"
#include "safetrack/daemon/config.hpp"
#include "safetrack/daemon/logging.hpp"

namespace {
constexpr int kExitStartFailure = 1;
constexpr int kExitConfigError = 2;

/// Everything after the command line. Throws what start-up cannot survive (no address space
/// for a thread or an allocation); main() names it.
int run(const std::string& config_path, bool check_only, std::shared_ptr<spdlog::logger>& log) {
  auto config = safetrack::daemon::load_config(config_path);
  if (!config) {
    for (const auto& error : config.error()) std::cerr << error.to_string() << '\n';
    std::cerr << "safetrackd: " << config.error().size() << " configuration error(s) in "
              << config_path << '\n';
    return kExitConfigError;
  }
  // The robot model is part of the configuration: a bad URDF or mesh is exit 2 as well.
  auto model = safetrack::daemon::load_configured_robot_model(*config);
  if (!model) {
    std::cerr << config_path << ": urdf: " << model.error() << '\n';
    std::cerr << "safetrackd: 1 configuration error(s) in " << config_path << '\n';
    return kExitConfigError;
  }
  // A camera that must be calibrated needs its accepted report, for this very mount.
  if (const auto refused = safetrack::daemon::check_calibration_reports(
          *config, std::filesystem::absolute(config_path).parent_path());
      !refused.empty()) {
    for (const auto& error : refused) std::cerr << config_path << ": " << error.to_string() << '\n';
    std::cerr << "safetrackd: " << refused.size() << " configuration error(s) in " << config_path
              << '\n';
    return kExitConfigError;
  }
  if (check_only) {
    std::cout << config_path << ": configuration is valid\n";
    return 0;
  }

  log = safetrack::daemon::setup_logging(config->logging);
  safetrack::daemon::log_effective_config(*log, *config, config_path);
  auto daemon = safetrack::daemon::Daemon::configure(*config, log, std::move(*model));
  if (!daemon) {
    log->critical("start-up failed: {}", daemon.error());
    return kExitStartFailure;
  }
  if (auto started = (*daemon)->start(); !started) {
    log->critical("start-up failed: {}", started.error());
    return kExitStartFailure;
  }
  const int code = (*daemon)->run_until_stopped();
  log->info("stopped");
  return code;
}

/// The named line of an exception that ended start-up, on the daemon's log when it has one.
int start_failure(const std::shared_ptr<spdlog::logger>& log, const std::string& what) {
  if (log) {
    log->critical("start-up failed: {}", what);
    log->flush();
  } else {
    std::cerr << "safetrackd: start-up failed: " << what << '\n';
  }
  return kExitStartFailure;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "safetrackd: tracks every obstacle around a mobile manipulator and tells its safety "
      "controller to slow down or stop"};
  std::string config_path;
  bool check_only = false;
  bool print_schema = false;
  app.add_option("-c,--config", config_path, "YAML configuration file");
  app.add_flag("--check-config", check_only,
               "validate the configuration, the robot model and its meshes, and exit");
  app.add_flag("--print-config-schema", print_schema,
               "print every configuration key with its type, default and meaning, and exit");
  CLI11_PARSE(app, argc, argv);

  if (print_schema) {
    safetrack::daemon::print_config_schema(std::cout);
    return 0;
  }
  if (config_path.empty()) {
    std::cerr << "safetrackd: --config FILE is required (see --help)\n";
    return kExitConfigError;
  }
  std::shared_ptr<spdlog::logger> log;
  // Out of address space, a thread or an allocation fails with an exception: name it and exit
  // 1 rather than abort (Daemon::start() has already stopped the threads it had created).
  try {
    return run(config_path, check_only, log);
  } catch (const std::system_error& e) {
    return start_failure(log,
                         fmt::format("system error: {} (errno {})", e.what(), e.code().value()));
  } catch (const std::bad_alloc& e) {
    return start_failure(log, fmt::format("out of memory: {}", e.what()));
  }
}
