// safetrackd: loads and validates the configuration, then runs the daemon until SIGINT/SIGTERM.
// Exit codes: 0 clean stop, 1 start-up failure (named in the log), 2 configuration error.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <iostream>

#include "daemon.hpp"
#include "safetrack/daemon/config.hpp"
#include "safetrack/daemon/logging.hpp"

namespace {
constexpr int kExitStartFailure = 1;
constexpr int kExitConfigError = 2;
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "safetrackd: tracks every obstacle around a mobile manipulator and tells its safety "
      "controller to slow down or stop"};
  std::string config_path;
  bool check_only = false;
  bool print_schema = false;
  app.add_option("-c,--config", config_path, "YAML configuration file");
  app.add_flag("--check-config", check_only, "validate the configuration and exit");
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

  auto config = safetrack::daemon::load_config(config_path);
  if (!config) {
    for (const auto& error : config.error()) std::cerr << error.to_string() << '\n';
    std::cerr << "safetrackd: " << config.error().size() << " configuration error(s) in "
              << config_path << '\n';
    return kExitConfigError;
  }
  if (check_only) {
    std::cout << config_path << ": configuration is valid\n";
    return 0;
  }

  auto log = safetrack::daemon::setup_logging(config->logging);
  safetrack::daemon::log_effective_config(*log, *config, config_path);
  auto daemon = safetrack::daemon::Daemon::configure(*config, log);
  if (!daemon) {
    log->critical("start-up failed: {}", daemon.error());
    return kExitStartFailure;
  }
  (*daemon)->start();
  const int code = (*daemon)->run_until_stopped();
  log->info("stopped");
  return code;
}
