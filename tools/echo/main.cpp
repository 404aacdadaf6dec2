// safetrack-echo: subscribes to safetrack DDS topics and prints every sample as one JSON line.
//
//   safetrack-echo [--topic tracks|safety|health|odometry|joint_states|plan|all]
//                  [--robot-id ID] [--domain N] [--count N] [--timeout-s S]
//
// Exit codes: 0 = --count samples received (or, without --count, stopped by timeout or signal);
// 1 = timeout or signal before --count samples arrived; 2 = usage or DDS error.
#include <CLI/CLI.hpp>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <memory>
#include <string>
#include <thread>
#include <type_traits>
#include <vector>

#include "echo_json.hpp"
#include "safetrack/ipc/dds/dds.hpp"

namespace {

namespace dds = safetrack::ipc::dds;

constexpr int kExitOk = 0;
constexpr int kExitIncomplete = 1;
constexpr int kExitError = 2;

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
  std::signal(SIGPIPE, SIG_IGN);  // a closed stdout ends the program through fflush's error
}

/// Writes one line and flushes. @return false if stdout is gone.
bool print_line(const std::string& line) {
  return std::fwrite(line.data(), 1, line.size(), stdout) == line.size() &&
         std::fputc('\n', stdout) != EOF && std::fflush(stdout) == 0;
}

/// One subscribed topic.
class Subscription {
 public:
  virtual ~Subscription() = default;
  /// Takes one sample and prints it. @return true if one was printed.
  virtual dds::DdsResult<bool> take_and_print() = 0;
};

template <typename Topic>
typename Topic::Sample make_sample() {
  using Sample = typename Topic::Sample;
  if constexpr (std::is_same_v<Sample, dds::TracksSample>) {
    return Sample(dds::limits::kMaxTracks, dds::limits::kMaxFootprintCells);
  } else if constexpr (std::is_same_v<Sample, dds::PlanSample>) {
    return Sample(dds::limits::kMaxTrajectoryPoints, dds::limits::kMaxJoints);
  } else {
    return Sample();
  }
}

template <typename Topic>
class TypedSubscription final : public Subscription {
 public:
  explicit TypedSubscription(dds::Reader<Topic> reader)
      : reader_(std::move(reader)), sample_(make_sample<Topic>()) {}

  dds::DdsResult<bool> take_and_print() override {
    auto taken = reader_.try_take_next(sample_);
    if (!taken) {
      return safetrack::Unexpected{taken.error()};
    }
    if (*taken == dds::TakeResult::kNoData) {
      return false;
    }
    // Strings from the wire may hold invalid UTF-8: replace it rather than throw.
    const std::string line = safetrack::tools::echo::to_json(sample_).dump(
        -1, ' ', false, nlohmann::json::error_handler_t::replace);
    if (!print_line(line)) {
      g_stop.store(true);
      return false;
    }
    return true;
  }

 private:
  dds::Reader<Topic> reader_;
  typename Topic::Sample sample_;
};

template <typename Topic>
dds::DdsStatus subscribe(dds::DdsContext& context, const std::string& robot_id, bool is_input,
                         std::vector<std::unique_ptr<Subscription>>& subscriptions) {
  dds::ReaderOptions options;
  options.robot_id = robot_id;
  options.deadline = std::chrono::nanoseconds{0};  // a monitor never asks for a deadline
  options.history_depth = 64;                      // keep bursts until printed
  // Outputs keep their QoS so that the current (transient-local) command and health arrive on
  // joining; inputs may come from publishers of any QoS, so match them all.
  options.match_any_writer = is_input;
  auto reader = dds::Reader<Topic>::create(context, options);
  if (!reader) {
    return safetrack::Unexpected{reader.error()};
  }
  subscriptions.push_back(std::make_unique<TypedSubscription<Topic>>(std::move(*reader)));
  return {};
}

}  // namespace

int main(int argc, char** argv) {
  install_signal_handlers();  // first, so that an early SIGTERM still ends the program cleanly
  CLI::App app{
      "Prints safetrack DDS samples as JSON lines (one object per sample, flushed per line).\n"
      "Exit codes: 0 = --count samples received (or, without --count, stopped by timeout or "
      "signal); 1 = timeout or signal before --count samples; 2 = usage or DDS error.\n"
      "Restrict DDS to this host with CYCLONEDDS_URI=file:///etc/safetrack/"
      "cyclonedds-loopback.xml."};
  std::string topic = "all";
  std::string robot_id;
  std::uint32_t domain = 0;
  std::size_t count = 0;
  double timeout_s = 0.0;
  app.add_option("--topic", topic, "Topic to print")
      ->check(
          CLI::IsMember({"tracks", "safety", "health", "odometry", "joint_states", "plan", "all"}))
      ->capture_default_str();
  app.add_option("--robot-id", robot_id, "Only this robot's samples (default: every robot)");
  app.add_option("--domain", domain, "DDS domain id")
      ->check(CLI::Range(0, 232))
      ->capture_default_str();
  app.add_option("--count", count,
                 "Exit after this many samples, all topics together (0 = no "
                 "limit)")
      ->capture_default_str();
  app.add_option("--timeout-s", timeout_s, "Exit after this many seconds (0 = no timeout)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? kExitOk : kExitError;
  }

  auto context = dds::DdsContext::create(dds::DdsContextOptions::for_domain(domain));
  if (!context) {
    std::fprintf(stderr, "safetrack-echo: %s\n", context.error().message.c_str());
    return kExitError;
  }
  std::vector<std::unique_ptr<Subscription>> subs;
  const bool all = topic == "all";
  dds::DdsStatus ok;
  if (ok && (all || topic == "tracks")) {
    ok = subscribe<dds::TracksTopic>(*context, robot_id, false, subs);
  }
  if (ok && (all || topic == "safety")) {
    ok = subscribe<dds::SafetyCommandTopic>(*context, robot_id, false, subs);
  }
  if (ok && (all || topic == "health")) {
    ok = subscribe<dds::HealthTopic>(*context, robot_id, false, subs);
  }
  if (ok && (all || topic == "odometry")) {
    ok = subscribe<dds::OdometryTopic>(*context, robot_id, true, subs);
  }
  if (ok && (all || topic == "joint_states")) {
    ok = subscribe<dds::JointStateTopic>(*context, robot_id, true, subs);
  }
  if (ok && (all || topic == "plan")) {
    ok = subscribe<dds::PlanTopic>(*context, robot_id, true, subs);
  }
  if (!ok) {
    std::fprintf(stderr, "safetrack-echo: %s\n", ok.error().message.c_str());
    return kExitError;
  }

  using Clock = std::chrono::steady_clock;
  const auto end = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                      std::chrono::duration<double>(timeout_s));
  std::size_t received = 0;
  while (!g_stop.load()) {
    bool printed_any = false;
    for (auto& sub : subs) {
      while (!g_stop.load() && (count == 0 || received < count)) {
        auto printed = sub->take_and_print();
        if (!printed) {
          // A sample that breaks the contract is reported and skipped; DDS errors are fatal.
          std::fprintf(stderr, "safetrack-echo: %s\n", printed.error().message.c_str());
          if (printed.error().code == dds::DdsErrc::kTake) {
            return kExitError;
          }
          continue;
        }
        if (!*printed) {
          break;
        }
        ++received;
        printed_any = true;
      }
    }
    if (count != 0 && received >= count) {
      return kExitOk;
    }
    if (timeout_s > 0.0 && Clock::now() >= end) {
      break;
    }
    if (!printed_any) {
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  }
  return count == 0 ? kExitOk : kExitIncomplete;
}
