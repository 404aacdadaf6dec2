#include "safetrack/daemon/realtime.hpp"

#include <alloca.h>
#include <fmt/format.h>
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/sysinfo.h>

#include <cerrno>
#include <cstring>
#include <ctime>

// Sanitizer builds map terabytes of shadow memory: mlockall would try to lock all of it.
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define SAFETRACK_SANITIZER_BUILD 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
#define SAFETRACK_SANITIZER_BUILD 1
#endif
#endif

namespace safetrack::daemon {
namespace {

std::string errno_text(int err) {
  return fmt::format("{} ({})", std::strerror(err), err);
}

int to_posix(SchedPolicy p) {
  switch (p) {
    case SchedPolicy::kFifo:
      return SCHED_FIFO;
    case SchedPolicy::kRoundRobin:
      return SCHED_RR;
    case SchedPolicy::kOther:
      break;
  }
  return SCHED_OTHER;
}

std::string policy_text(SchedPolicy p) {
  switch (p) {
    case SchedPolicy::kFifo:
      return "SCHED_FIFO";
    case SchedPolicy::kRoundRobin:
      return "SCHED_RR";
    case SchedPolicy::kOther:
      break;
  }
  return "SCHED_OTHER";
}

void apply_affinity(const std::vector<int>& cpus, const std::string& who,
                    std::vector<std::string>& warnings) {
  if (cpus.empty()) return;
  const int configured = get_nprocs_conf();
  cpu_set_t set;
  CPU_ZERO(&set);
  std::vector<int> usable;
  for (const int cpu : cpus) {
    if (cpu < 0 || cpu >= configured || cpu >= CPU_SETSIZE) {
      warnings.push_back(fmt::format("{}: CPU {} does not exist (this machine has CPUs 0-{})", who,
                                     cpu, configured - 1));
      continue;
    }
    CPU_SET(static_cast<std::size_t>(cpu), &set);
    usable.push_back(cpu);
  }
  if (usable.empty()) {
    warnings.push_back(fmt::format("{}: no usable CPU in the list; CPU affinity unchanged", who));
    return;
  }
  if (const int r = pthread_setaffinity_np(pthread_self(), sizeof(set), &set); r != 0) {
    warnings.push_back(fmt::format("{}: cannot set CPU affinity to {}: {}; affinity unchanged", who,
                                   fmt::join(usable, ","), errno_text(r)));
    return;
  }
  // The kernel intersects the mask with the cpuset the process may use: check what we got.
  cpu_set_t got;
  CPU_ZERO(&got);
  if (pthread_getaffinity_np(pthread_self(), sizeof(got), &got) == 0) {
    for (const int cpu : usable) {
      if (!CPU_ISSET(static_cast<std::size_t>(cpu), &got)) {
        warnings.push_back(
            fmt::format("{}: CPU {} is not available to this process (cpuset)", who, cpu));
      }
    }
  }
}

// Keeps the compiler from dropping the writes to the prefaulted stack.
[[gnu::noinline]] void touch_stack(std::size_t bytes) {
  auto* volatile stack = static_cast<volatile unsigned char*>(alloca(bytes));
  const long page = sysconf(_SC_PAGESIZE);
  const std::size_t step = page > 0 ? static_cast<std::size_t>(page) : 4096U;
  for (std::size_t i = 0; i < bytes; i += step) stack[i] = 0;
}

}  // namespace

MonoTimeNs mono_now_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<MonoTimeNs>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

std::vector<std::string> apply_thread_policy(const ThreadConfig& config,
                                             std::string_view thread_name) {
  std::vector<std::string> warnings;
  const std::string name(thread_name.substr(0, 15));  // the kernel's limit: 16 with the NUL
  const std::string who = fmt::format("thread {}", thread_name);
  if (!name.empty()) {
    if (const int r = pthread_setname_np(pthread_self(), name.c_str()); r != 0) {
      warnings.push_back(fmt::format("{}: cannot set the thread name: {}", who, errno_text(r)));
    }
  }

  const int policy = to_posix(config.policy);
  sched_param param{};
  param.sched_priority = config.policy == SchedPolicy::kOther ? 0 : config.priority;
  const int lo = sched_get_priority_min(policy);
  const int hi = sched_get_priority_max(policy);
  if (param.sched_priority < lo || param.sched_priority > hi) {
    warnings.push_back(
        fmt::format("{}: priority {} is outside [{}, {}] for {}; scheduling "
                    "unchanged",
                    who, config.priority, lo, hi, policy_text(config.policy)));
  } else if (const int r = pthread_setschedparam(pthread_self(), policy, &param); r != 0) {
    warnings.push_back(
        fmt::format("{}: cannot set {} priority {}: {}; it keeps its current scheduling. Real-time "
                    "scheduling needs CAP_SYS_NICE or LimitRTPRIO (see systemd/safetrackd.service)",
                    who, policy_text(config.policy), param.sched_priority, errno_text(r)));
  }

  apply_affinity(config.cpus, who, warnings);
  return warnings;
}

std::optional<std::string> lock_memory(std::size_t prefault_stack_bytes) {
  std::optional<std::string> warning;
#ifdef SAFETRACK_SANITIZER_BUILD
  warning = "memory not locked: sanitizer build (its shadow memory cannot be locked)";
#else
  if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0) {
    warning = fmt::format(
        "cannot lock memory (mlockall): {}; pages may be swapped out, adding latency. Needs "
        "CAP_IPC_LOCK or LimitMEMLOCK=infinity (see systemd/safetrackd.service)",
        errno_text(errno));
  }
#endif
  prefault_stack(prefault_stack_bytes);
  return warning;
}

void prefault_stack(std::size_t bytes) {
  if (bytes > 0) touch_stack(bytes);
}

PeriodicTimer::PeriodicTimer(std::chrono::nanoseconds period, MonoTimeNs start_ns)
    : period_ns_(period.count() > 0 ? period.count() : 1),
      start_ns_(start_ns),
      next_ns_(start_ns + period_ns_) {}

void sleep_until_ns(MonoTimeNs deadline_ns) {
  timespec deadline{};
  deadline.tv_sec = static_cast<std::time_t>(deadline_ns / 1'000'000'000);
  deadline.tv_nsec = static_cast<long>(deadline_ns % 1'000'000'000);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &deadline, nullptr) == EINTR) {
  }
}

std::uint64_t PeriodicTimer::wait_next() {
  sleep_until_ns(next_ns_);
  const MonoTimeNs now = mono_now_ns();
  const std::uint64_t missed =
      now > next_ns_ ? static_cast<std::uint64_t>((now - next_ns_) / period_ns_) : 0U;
  ++wakeups_;
  overruns_ += missed;
  next_ns_ += static_cast<std::int64_t>(missed + 1) * period_ns_;
  return missed;
}

}  // namespace safetrack::daemon
