#include "safetrack/daemon/logging.hpp"

#include <fmt/format.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/sinks/systemd_sink.h>
#include <spdlog/spdlog.h>

#include <cstdlib>
#include <sstream>

namespace safetrack::daemon {
namespace {

bool env_set(const char* name) {
  const char* v = std::getenv(name);
  return v != nullptr && v[0] != '\0';
}

}  // namespace

bool started_by_systemd() {
  return env_set("INVOCATION_ID") || env_set("JOURNAL_STREAM");
}

LogSink resolve_sink(LogSink configured, bool by_systemd) {
  if (configured != LogSink::kAuto) return configured;
  return by_systemd ? LogSink::kJournal : LogSink::kConsole;
}

spdlog::level::level_enum to_spdlog(LogLevel level) {
  switch (level) {
    case LogLevel::kTrace:
      return spdlog::level::trace;
    case LogLevel::kDebug:
      return spdlog::level::debug;
    case LogLevel::kInfo:
      return spdlog::level::info;
    case LogLevel::kWarn:
      return spdlog::level::warn;
    case LogLevel::kError:
      return spdlog::level::err;
    case LogLevel::kCritical:
      return spdlog::level::critical;
  }
  return spdlog::level::info;
}

std::shared_ptr<spdlog::logger> setup_logging(const LoggingConfig& config,
                                              const std::string& name) {
  std::shared_ptr<spdlog::sinks::sink> sink;
  if (resolve_sink(config.sink, started_by_systemd()) == LogSink::kJournal) {
    // The journal stamps and prioritises each entry itself: send the bare message.
    sink = std::make_shared<spdlog::sinks::systemd_sink_mt>(name, false);
  } else {
    // Colour only when stderr is a terminal (spdlog's automatic colour mode).
    auto console = std::make_shared<spdlog::sinks::stderr_color_sink_mt>();
    console->set_pattern("%Y-%m-%d %H:%M:%S.%e %^%-5l%$ [%t] %v");
    sink = console;
  }
  auto logger = std::make_shared<spdlog::logger>(name, sink);
  logger->set_level(to_spdlog(config.level));
  logger->flush_on(spdlog::level::warn);
  spdlog::set_default_logger(logger);
  return logger;
}

void log_effective_config(spdlog::logger& logger, const Config& config,
                          const std::filesystem::path& source) {
  logger.info("effective configuration (from {}):", source.string());
  std::istringstream lines(effective_config_yaml(config));
  for (std::string line; std::getline(lines, line);) logger.info("  {}", line);
  for (const std::string& a : assumptions(config)) logger.info("assumption: {}", a);
}

RateLimiter::Decision RateLimiter::occur(std::string_view key, MonoTimeNs now_ns) {
  auto it = states_.find(key);
  if (it == states_.end()) {
    states_.emplace(std::string(key), State{now_ns, 0});
    return Decision{true, 0};
  }
  State& s = it->second;
  if (now_ns - s.last_report_ns >= interval_ns_) {
    const Decision d{true, s.suppressed};
    s = State{now_ns, 0};
    return d;
  }
  ++s.suppressed;
  return Decision{false, s.suppressed};
}

std::vector<RateLimiter::Pending> RateLimiter::take_due(MonoTimeNs now_ns) {
  std::vector<Pending> due;
  for (auto& [key, s] : states_) {
    if (s.suppressed > 0 && now_ns - s.last_report_ns >= interval_ns_) {
      due.push_back(Pending{key, s.suppressed});
      s = State{now_ns, 0};
    }
  }
  return due;
}

RateLimitedLog::RateLimitedLog(std::shared_ptr<spdlog::logger> logger,
                               std::chrono::nanoseconds interval)
    : logger_(std::move(logger)), limiter_(interval) {}

std::string RateLimitedLog::with_count(std::string_view message, std::uint64_t suppressed) {
  if (suppressed == 0) return std::string(message);
  return fmt::format("{} (x{} since last report)", message, suppressed);
}

bool RateLimitedLog::log(spdlog::level::level_enum level, std::string_view key,
                         std::string_view message, MonoTimeNs now_ns) {
  std::lock_guard lock(mutex_);
  const RateLimiter::Decision d = limiter_.occur(key, now_ns);
  if (auto it = last_.find(key); it != last_.end()) {
    it->second.level = level;
    it->second.message.assign(message);  // reuses the string's capacity
  } else {
    last_.emplace(std::string(key), Last{level, std::string(message)});
  }
  if (d.emit && logger_) logger_->log(level, "{}", with_count(message, d.suppressed));
  return d.emit;
}

void RateLimitedLog::flush(MonoTimeNs now_ns) {
  std::lock_guard lock(mutex_);
  for (const RateLimiter::Pending& p : limiter_.take_due(now_ns)) {
    const auto it = last_.find(p.key);
    if (it == last_.end() || !logger_) continue;
    logger_->log(it->second.level, "{}", with_count(it->second.message, p.suppressed));
  }
}

}  // namespace safetrack::daemon
