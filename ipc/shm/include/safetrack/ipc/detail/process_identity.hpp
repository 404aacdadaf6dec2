#pragma once
// Who owns a segment, and is that process still the one that created it? A pid alone is not
// enough: after a crash the kernel may hand the pid to an unrelated process, so every owner record
// carries the process start time as well (clock ticks since boot, field 22 of /proc/<pid>/stat).
// All processes that share a ring must share one pid namespace.
#include <sys/types.h>

#include <cstdint>
#include <optional>

namespace safetrack::ipc::detail {

struct ProcessIdentity {
  pid_t pid{0};
  std::uint64_t start_time{0};  ///< clock ticks since boot; 0 if /proc could not be read
};

enum class Liveness : std::uint8_t {
  kAlive,   ///< the process runs and (if both start times are known) started at the given time
  kDead,    ///< no such process, or a zombie
  kReused,  ///< a process with that pid runs, but it started at another time
};

/// Start time and state of a process from /proc/<pid>/stat; nullopt if it cannot be read.
struct ProcStat {
  char state{'?'};  ///< 'R', 'S', 'Z', ...
  std::uint64_t start_time{0};
};
std::optional<ProcStat> read_proc_stat(pid_t pid);

/// The calling process.
ProcessIdentity self_identity();

/// Judges whether `pid` still denotes the process that started at `start_time`. `start_mask`
/// selects the bits of the start time to compare (claim words keep only the low 32 bits). A start
/// time of 0 means unknown: then only existence counts. When the kernel says the pid exists but
/// /proc cannot be read, the answer is kAlive (the conservative choice: never steal a live
/// owner's segment).
Liveness probe_process(pid_t pid, std::uint64_t start_time,
                       std::uint64_t start_mask = ~std::uint64_t{0});

}  // namespace safetrack::ipc::detail
