#pragma once
// Logging set-up: a console sink (coloured on a TTY) when run by hand, the systemd journal when
// run by systemd or when configured. And a rate limiter so a repeating fault is logged once, then
// at most once per interval with the count of what it held back.
//
// The fusion thread never logs (no I/O on the hot path); driver and supervisor threads may.
#include <spdlog/logger.h>

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <vector>

#include "safetrack/core/types.hpp"
#include "safetrack/daemon/config.hpp"
#include "safetrack/daemon/realtime.hpp"

namespace safetrack::daemon {

/// Whether systemd started this process (INVOCATION_ID or JOURNAL_STREAM is set).
bool started_by_systemd();

/// The sink `configured` means here: auto = journal when started by systemd, else console.
LogSink resolve_sink(LogSink configured, bool by_systemd);

spdlog::level::level_enum to_spdlog(LogLevel level);

/// Creates the logger named `name` for `config`, makes it spdlog's default and returns it.
std::shared_ptr<spdlog::logger> setup_logging(const LoggingConfig& config,
                                              const std::string& name = "safetrackd");

/// Logs the start-up report: where the config came from, the effective configuration (one log
/// line per YAML line, so the journal keeps it readable) and the assumptions().
void log_effective_config(spdlog::logger& logger, const Config& config,
                          const std::filesystem::path& source);

/// The decision half of RateLimitedLog, with injected times.
class RateLimiter {
 public:
  struct Decision {
    bool emit{false};
    std::uint64_t suppressed{0};  ///< occurrences held back since the last emitted one
  };
  struct Pending {
    std::string key;
    std::uint64_t suppressed{0};
  };

  explicit RateLimiter(std::chrono::nanoseconds interval) : interval_ns_(interval.count()) {}

  /// One occurrence of fault `key`: emit the first, then at most one per interval.
  Decision occur(std::string_view key, MonoTimeNs now_ns);
  /// Faults with held-back occurrences whose interval has passed: report them now (they count
  /// as reported). For faults that went quiet, whose counts would otherwise never show.
  std::vector<Pending> take_due(MonoTimeNs now_ns);

 private:
  struct State {
    MonoTimeNs last_report_ns{0};
    std::uint64_t suppressed{0};
  };
  std::int64_t interval_ns_;
  std::map<std::string, State, std::less<>> states_;
};

/// Rate-limited logging of repeated faults, keyed by fault kind, e.g.
///   log.log(spdlog::level::warn, "front_left/malformed", "sensor front_left: malformed telegram");
/// logs the first occurrence, then at most one line per interval:
///   "sensor front_left: malformed telegram (x37 since last report)"
/// where 37 is the number of occurrences held back since the last line. Thread-safe.
class RateLimitedLog {
 public:
  RateLimitedLog(std::shared_ptr<spdlog::logger> logger, std::chrono::nanoseconds interval);

  /// @return whether a line was logged.
  bool log(spdlog::level::level_enum level, std::string_view key, std::string_view message,
           MonoTimeNs now_ns = mono_now_ns());
  /// Logs the held-back counts of faults that went quiet; call now and then (supervisor loop).
  void flush(MonoTimeNs now_ns = mono_now_ns());

  /// "message (xN since last report)", or the message alone when N is 0.
  static std::string with_count(std::string_view message, std::uint64_t suppressed);

 private:
  struct Last {
    spdlog::level::level_enum level;
    std::string message;
  };
  std::mutex mutex_;
  std::shared_ptr<spdlog::logger> logger_;
  RateLimiter limiter_;
  std::map<std::string, Last, std::less<>> last_;
};

}  // namespace safetrack::daemon
