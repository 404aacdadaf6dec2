// safetrack-driver --config FILE --sensor NAME: runs one sensor's driver (a sensor of
// `process: separate`) at its rate and writes its shm ring and status ring, which safetrackd
// attaches to as their consumer. The same SensorHost as safetrackd's sensor threads; a crash
// here only makes the sensor stale in the daemon. A Kinect with kinect.replay_path reads its
// fakenect recording in this process (re-executed with fakenect's libfreenect), so the frames go
// from the replay into the ring, without the pump's pipe.
// Exit codes: 0 stopped by SIGINT/SIGTERM, 1 start-up failure (named), 2 configuration error.
#include <fmt/format.h>
#include <signal.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <optional>
#include <string>
#include <thread>
#include <variant>

#include "daemon.hpp"
#include "safetrack/daemon/config.hpp"
#include "safetrack/daemon/logging.hpp"
#include "safetrack/daemon/realtime.hpp"
#include "safetrack/drivers/sim/sim_world.hpp"
#include "sensor_host.hpp"

namespace {
using namespace safetrack;
using namespace safetrack::daemon;

constexpr int kExitStartFailure = 1;
constexpr int kExitConfigError = 2;
/// Set in the re-executed process that already has fakenect's environment.
constexpr const char* kFakenectMarker = "SAFETRACK_DRIVER_FAKENECT";

std::atomic<bool> stop_requested{false};

void on_stop_signal(int /*signal*/) {
  stop_requested.store(true);
}

/// fakenect replaces libfreenect through the dynamic linker: the process must start with it on
/// LD_LIBRARY_PATH. Returns only if the re-exec failed (with the reason).
std::string reexec_with_fakenect(const KinectConfig& kinect, char** argv) {
  ::setenv("FAKENECT_PATH", kinect.replay_path.c_str(), 1);
  ::setenv("LD_LIBRARY_PATH", kinect.fakenect_library_dir.c_str(), 1);
  ::setenv(kFakenectMarker, "1", 1);
  ::execv("/proc/self/exe", argv);
  return fmt::format("cannot re-execute with fakenect's libfreenect: {}", std::strerror(errno));
}

int run(const std::string& config_path, const std::string& sensor_name, char** argv) {
  auto config = load_config(config_path);
  if (!config) {
    for (const auto& error : config.error()) std::cerr << error.to_string() << '\n';
    std::cerr << "safetrack-driver: " << config.error().size() << " configuration error(s) in "
              << config_path << '\n';
    return kExitConfigError;
  }
  std::size_t index = config->sensors.size();
  for (std::size_t i = 0; i < config->sensors.size(); ++i) {
    if (config->sensors[i].name == sensor_name) index = i;
  }
  if (index == config->sensors.size()) {
    std::cerr << "safetrack-driver: --sensor " << sensor_name << ": no sensor of that name in "
              << config_path << '\n';
    return kExitConfigError;
  }
  SensorConfig& sc = config->sensors[index];
  if (sc.process != SensorProcess::kSeparate) {
    std::cerr << "safetrack-driver: sensors[" << index << "].process: sensor '" << sensor_name
              << "' runs in the daemon (in_daemon); set process: separate to run it here\n";
    return kExitConfigError;
  }
  if (auto* kinect = std::get_if<KinectConfig>(&sc.driver);
      kinect != nullptr && !kinect->replay_path.empty()) {
    if (std::getenv(kFakenectMarker) == nullptr) {
      std::cerr << "safetrack-driver: " << reexec_with_fakenect(*kinect, argv) << '\n';
      return kExitStartFailure;
    }
    // This process is the replay: libfreenect here is fakenect's, with its one device.
    kinect->replay_path.clear();
    kinect->serial.clear();
    kinect->index = 0;
  }

  auto model = load_configured_robot_model(*config);
  if (!model) {
    std::cerr << config_path << ": urdf: " << model.error() << '\n';
    return kExitConfigError;
  }

  auto log = setup_logging(config->logging);
  const MonoTimeNs epoch_ns = scenario_epoch_ns(*config, mono_now_ns());
  std::optional<sim::SimWorld> world;
  if (config->simulation) {
    auto made = sim::SimWorld::from_scenario(enum_name(config->simulation->scenario));
    if (!made) {
      log->critical("start-up failed: simulation.scenario: {}", made.error());
      return kExitConfigError;
    }
    world.emplace(std::move(*made));
  }
  DriverResources resources;
  resources.world = world ? &*world : nullptr;
  resources.robot_model = *model ? &**model : nullptr;
  resources.epoch_ns = epoch_ns;
  auto built = build_sensor_driver(*config, index, resources);
  if (!built) {
    log->critical("start-up failed: {}", built.error());
    return kExitStartFailure;
  }
  // The producer creates both segments (a stale one of a dead driver is replaced).
  auto ring = create_sensor_ring(*config, index, ipc::Role::kProducer, false, *log);
  if (!ring) {
    log->critical("start-up failed: {}", ring.error());
    return kExitStartFailure;
  }
  auto status = create_sensor_ring(*config, index, ipc::Role::kProducer, true, *log);
  if (!status) {
    log->critical("start-up failed: {}", status.error());
    return kExitStartFailure;
  }
  if (config->realtime.lock_memory) {
    if (auto warning = lock_memory()) log->warn("{}", *warning);
  }
  SensorThreadCounters counters;
  SensorHost::Options options;
  options.index = static_cast<std::uint16_t>(index);
  options.epoch_ns = epoch_ns;
  options.fault_injection = config->fault_injection;
  SensorHost host(sc, options, *built->driver, built->kinect, *ring, counters, log);
  host.set_status_ring(&*status);
  log->info("safetrack-driver: sensor '{}' ({}{}{}), ring {}, pid {}", sc.name, sc.type_name(),
            built->device.empty() ? "" : " at ", built->device, ring->name(), ::getpid());
  host.run(stop_requested);
  log->info("safetrack-driver: sensor '{}' stopped", sc.name);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "safetrack-driver: runs one sensor's driver of a safetrack configuration in its own "
      "process and writes its shared-memory ring for safetrackd"};
  std::string config_path;
  std::string sensor;
  app.add_option("-c,--config", config_path, "YAML configuration file (the daemon's)")->required();
  app.add_option("-s,--sensor", sensor, "name of the sensor to run (its process: separate)")
      ->required();
  CLI11_PARSE(app, argc, argv);
  struct sigaction action {};
  action.sa_handler = on_stop_signal;
  sigemptyset(&action.sa_mask);
  ::sigaction(SIGINT, &action, nullptr);
  ::sigaction(SIGTERM, &action, nullptr);
  try {
    return run(config_path, sensor, argv);
  } catch (const std::exception& e) {
    std::cerr << "safetrack-driver: start-up failed: " << e.what() << '\n';
    return kExitStartFailure;
  }
}
