// ShmRing versus boost::lockfree::spsc_queue, same item sizes, same run:
//   * Throughput: a producer thread (CPU 0) pushes items into a 1024-slot queue as fast as it can,
//     retrying on full; a consumer thread (CPU 1) copies every item out. Two consumer styles:
//     "batch" (consume_all on both queues) and "pop" (one item per call, as rigtorp's benchmark).
//   * Round trip: ping-pong of one item through two queues between the two threads.
// Items: 8 bytes (rigtorp's int benchmark), 1 KiB, and "lidar": one SICK TiM batch (9780 bytes)
// in the daemon's real lidar ring (16 slots of 32768 bytes). Process* rows: the producer (or the
// echo) is a fork()ed process, the queue in shared memory (boost's placed in an anonymous shared
// mapping), as with a separate driver process.
// Run from a non-sanitized build:  bench_ring   (defaults: 5 repetitions, random interleaving;
// bench/ring/summarize.py turns --benchmark_out JSON into the table of ipc/README.md)
#include <benchmark/benchmark.h>
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <boost/lockfree/spsc_queue.hpp>
#include <cstdio>
#include <cstring>
#include <memory>
#include <new>
#include <optional>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "safetrack/ipc/shm_ring.hpp"

namespace {

using safetrack::ipc::CreateOptions;
using safetrack::ipc::Role;
using safetrack::ipc::ShmRing;

constexpr std::size_t kCapacity = 1024;
constexpr std::uint64_t kItemsPerIteration = 1 << 16;

inline void cpu_relax() {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();
#elif defined(__aarch64__)
  asm volatile("yield");
#endif
}

/// CPU time of the calling thread [s].
double thread_cpu_s() {
  timespec now{};
  ::clock_gettime(CLOCK_THREAD_CPUTIME_ID, &now);
  return static_cast<double>(now.tv_sec) + static_cast<double>(now.tv_nsec) * 1e-9;
}
/// CLOCK_MONOTONIC [s].
double wall_s() {
  timespec now{};
  ::clock_gettime(CLOCK_MONOTONIC, &now);
  return static_cast<double>(now.tv_sec) + static_cast<double>(now.tv_nsec) * 1e-9;
}

bool pin_to_cpu(int cpu) {
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(cpu, &set);
  return ::pthread_setaffinity_np(::pthread_self(), sizeof(set), &set) == 0;
}

template <std::size_t N>
struct Item {
  alignas(8) std::array<std::byte, N> bytes{};
};

// ---- adapters: one interface over both queues ---------------------------------------------------

/// `SlotBytes`: the ring's slot size (the daemon's lidar rings carry a batch of up to
/// batch_bytes(beams) in a larger slot); `Capacity`: slots.
template <std::size_t N, std::size_t SlotBytes = N, std::size_t Capacity = kCapacity>
class ShmRingQueue {
 public:
  ShmRingQueue() {
    static std::atomic<int> counter{0};
    const std::string name = "/safetrack_bench_ring_" + std::to_string(::getpid()) + "_" +
                             std::to_string(counter.fetch_add(1));
    CreateOptions options;
    options.role = Role::kProducerConsumer;
    auto ring = ShmRing::create(name, SlotBytes, Capacity, options);
    if (!ring) {
      std::fprintf(stderr, "%s\n", ring.error().message.c_str());
      std::abort();
    }
    ring_.emplace(std::move(ring).value());
  }
  bool push(const Item<N>& item) {
    return ring_->try_push(std::as_bytes(std::span(item.bytes)), 0);
  }
  template <class F>
  std::size_t consume_all(F& f) {
    return ring_->consume_all([&](std::span<const std::byte> p) { f(p.data()); });
  }
  template <class F>
  bool pop_one(F& f) {
    return ring_->try_pop([&](std::span<const std::byte> p) { f(p.data()); });
  }

 private:
  std::optional<ShmRing> ring_;
};

/// push/consume over a boost spsc_queue that Derived::queue() returns.
template <class Derived, std::size_t N>
class BoostAdapter {
 public:
  bool push(const Item<N>& item) { return self().queue().push(item); }
  template <class F>
  std::size_t consume_all(F& f) {
    auto call = [&](const Item<N>& item) { f(item.bytes.data()); };
    return self().queue().consume_all(call);
  }
  template <class F>
  bool pop_one(F& f) {
    auto call = [&](const Item<N>& item) { f(item.bytes.data()); };
    return self().queue().consume_one(call);
  }

 private:
  Derived& self() { return static_cast<Derived&>(*this); }
};

template <std::size_t N, std::size_t SlotBytes = N, std::size_t Capacity = kCapacity>
class BoostQueue : public BoostAdapter<BoostQueue<N, SlotBytes, Capacity>, N> {
 public:
  boost::lockfree::spsc_queue<Item<N>>& queue() { return queue_; }

 private:
  boost::lockfree::spsc_queue<Item<N>> queue_{Capacity};
};

/// boost's queue with its storage inline (compile-time capacity), placed in an anonymous shared
/// mapping so that a fork()ed producer and the parent share it: boost across processes.
template <std::size_t N, std::size_t SlotBytes = N, std::size_t Capacity = kCapacity>
class BoostSharedQueue : public BoostAdapter<BoostSharedQueue<N, SlotBytes, Capacity>, N> {
  using Queue = boost::lockfree::spsc_queue<Item<N>, boost::lockfree::capacity<Capacity>>;

 public:
  BoostSharedQueue() {
    void* memory = ::mmap(nullptr, sizeof(Queue), PROT_READ | PROT_WRITE,
                          MAP_SHARED | MAP_ANONYMOUS | MAP_POPULATE, -1, 0);
    if (memory == MAP_FAILED) std::abort();
    queue_ = ::new (memory) Queue();
  }
  ~BoostSharedQueue() {
    queue_->~Queue();
    ::munmap(queue_, sizeof(Queue));
  }
  BoostSharedQueue(const BoostSharedQueue&) = delete;
  BoostSharedQueue& operator=(const BoostSharedQueue&) = delete;
  Queue& queue() { return *queue_; }

 private:
  Queue* queue_{nullptr};
};

enum class ConsumerStyle { kBatch, kPop };

// ---- throughput ---------------------------------------------------------------------------------

/// State shared by the two benchmark threads, each field on its own line pair so that the harness
/// itself adds no false sharing; the threads copy everything else they need into locals.
struct alignas(128) Control {
  std::atomic<std::uint64_t> consumed{0};  ///< progress, published by the consumer now and then
  alignas(128) std::atomic<bool> stop{false};
  alignas(128) std::atomic<bool> bad{false};
  double peer_cpu_share{0.0};  ///< written by the peer thread before it exits
};

/// Both threads spin, so each should own a CPU for the whole run. A share well below 1 means
/// that other processes took the CPU away and the repetition measured the scheduler, not the
/// queue: the counters make such repetitions visible in the output.
void report_cpu_shares(benchmark::State& state, double own_cpu_s, double wall_start_s,
                       const Control& control) {
  const double wall = wall_s() - wall_start_s;
  state.counters["producer_cpu"] = own_cpu_s / wall;
  state.counters["consumer_cpu"] = control.peer_cpu_share;
}

void set_items(benchmark::State& state, std::size_t item_bytes) {
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * kItemsPerIteration));
  state.SetBytesProcessed(
      static_cast<std::int64_t>(state.iterations() * kItemsPerIteration * item_bytes));
}

template <class Queue, std::size_t N, ConsumerStyle kStyle>
void BM_Throughput(benchmark::State& state) {
  auto queue_owner = std::make_unique<Queue>();
  auto control_owner = std::make_unique<Control>();
  Queue* queue = queue_owner.get();
  Control* control = control_owner.get();

  const double wall_start = wall_s();
  const double cpu_start = thread_cpu_s();
  std::thread consumer([queue, control] {
    pin_to_cpu(1);
    const double peer_wall_start = wall_s();
    const double peer_cpu_start = thread_cpu_s();
    alignas(64) std::array<std::byte, N> sink{};
    std::uint64_t expected = 0;
    std::uint64_t published = 0;
    bool bad = false;
    auto take = [&](const std::byte* data) {
      std::memcpy(sink.data(), data, N);  // the consumer copies every item out
      std::uint64_t seq;
      std::memcpy(&seq, sink.data(), sizeof(seq));
      bad |= seq != expected;
      ++expected;
    };
    while (!control->stop.load(std::memory_order_relaxed)) {
      const std::size_t got =
          kStyle == ConsumerStyle::kBatch ? queue->consume_all(take) : queue->pop_one(take);
      // Publish progress rarely (every 4096 items) or when idle, so that the counter itself does
      // not add a shared-line write per item.
      if ((got == 0 && published != expected) || expected - published >= 4096) {
        published = expected;
        control->consumed.store(expected, std::memory_order_release);
      }
      if (got == 0) {
        cpu_relax();
      }
    }
    benchmark::DoNotOptimize(sink);
    control->bad.store(bad);
    control->peer_cpu_share = (thread_cpu_s() - peer_cpu_start) / (wall_s() - peer_wall_start);
  });

  Item<N> item{};
  std::uint64_t seq = 0;
  for (auto _ : state) {
    const std::uint64_t end = seq + kItemsPerIteration;
    for (; seq < end; ++seq) {
      std::memcpy(item.bytes.data(), &seq, sizeof(seq));
      while (!queue->push(item)) {
        cpu_relax();
      }
    }
    while (control->consumed.load(std::memory_order_acquire) < seq) {
      cpu_relax();
    }
  }
  const double own_cpu = thread_cpu_s() - cpu_start;
  control->stop.store(true);
  consumer.join();
  report_cpu_shares(state, own_cpu, wall_start, *control);
  if (control->bad.load()) {
    state.SkipWithError("consumer saw items out of order");
  }
  set_items(state, N);
}

// ---- round trip ---------------------------------------------------------------------------------

/// The echo side: returns every item from `ping` on `pong` until told to stop.
template <class Queue, std::size_t N>
void echo_until_stopped(Queue* ping, Queue* pong, const Control* control) {
  Item<N> item{};
  auto take = [&](const std::byte* data) { std::memcpy(item.bytes.data(), data, N); };
  while (!control->stop.load(std::memory_order_relaxed)) {
    if (ping->pop_one(take)) {
      while (!pong->push(item)) {
        cpu_relax();
      }
    } else {
      cpu_relax();
    }
  }
}

/// The timed side: one item out on `ping` and back on `pong` per iteration.
template <class Queue, std::size_t N>
void ping_pong(benchmark::State& state, Queue* ping, Queue* pong) {
  Item<N> item{};
  Item<N> back{};
  auto take = [&](const std::byte* data) { std::memcpy(back.bytes.data(), data, N); };
  std::uint64_t seq = 0;
  for (auto _ : state) {
    std::memcpy(item.bytes.data(), &seq, sizeof(seq));
    while (!ping->push(item)) {
      cpu_relax();
    }
    while (!pong->pop_one(take)) {
      cpu_relax();
    }
    ++seq;
  }
  std::uint64_t last;
  std::memcpy(&last, back.bytes.data(), sizeof(last));
  if (seq > 0 && last != seq - 1) {
    state.SkipWithError("echo returned the wrong item");
  }
}

template <class Queue, std::size_t N>
void BM_RoundTrip(benchmark::State& state) {
  auto ping_owner = std::make_unique<Queue>();
  auto pong_owner = std::make_unique<Queue>();
  auto control_owner = std::make_unique<Control>();
  Queue* ping = ping_owner.get();
  Queue* pong = pong_owner.get();
  Control* control = control_owner.get();

  const double wall_start = wall_s();
  const double cpu_start = thread_cpu_s();
  std::thread echo([ping, pong, control] {
    pin_to_cpu(1);
    const double peer_wall_start = wall_s();
    const double peer_cpu_start = thread_cpu_s();
    echo_until_stopped<Queue, N>(ping, pong, control);
    control->peer_cpu_share = (thread_cpu_s() - peer_cpu_start) / (wall_s() - peer_wall_start);
  });
  ping_pong<Queue, N>(state, ping, pong);
  const double own_cpu = thread_cpu_s() - cpu_start;
  control->stop.store(true);
  echo.join();
  report_cpu_shares(state, own_cpu, wall_start, *control);
}

// ---- across processes ---------------------------------------------------------------------------

/// Control words in an anonymous shared mapping, seen by the parent and its fork()ed child.
class SharedControl {
 public:
  SharedControl() {
    void* memory =
        ::mmap(nullptr, sizeof(Control), PROT_READ | PROT_WRITE, MAP_SHARED | MAP_ANONYMOUS, -1, 0);
    if (memory == MAP_FAILED) std::abort();
    control_ = ::new (memory) Control();
  }
  ~SharedControl() { ::munmap(control_, sizeof(Control)); }
  SharedControl(const SharedControl&) = delete;
  SharedControl& operator=(const SharedControl&) = delete;
  Control* operator->() { return control_; }
  Control* get() { return control_; }

 private:
  Control* control_{nullptr};
};

/// Runs `body` in a fork()ed child pinned to CPU 0 (it writes its CPU share into the control
/// block before exiting); the parent (the consumer) moves to CPU 1 meanwhile.
template <class Body>
pid_t fork_pinned(Control* control, Body body) {
  const pid_t child = ::fork();
  if (child == 0) {
    pin_to_cpu(0);
    const double wall_start = wall_s();
    const double cpu_start = thread_cpu_s();
    body();
    control->peer_cpu_share = (thread_cpu_s() - cpu_start) / (wall_s() - wall_start);
    ::_exit(0);
  }
  pin_to_cpu(1);
  return child;
}

/// The producer is a fork()ed process (as a separate driver), the consumer the benchmark's own
/// thread; the queue lives in memory both map. The consumer copies every item out and checks
/// its sequence number; an iteration is kItemsPerIteration items.
template <class Queue, std::size_t N>
void BM_ThroughputProcess(benchmark::State& state) {
  auto queue_owner = std::make_unique<Queue>();
  Queue* queue = queue_owner.get();
  SharedControl control;
  const double wall_start = wall_s();
  const double cpu_start = thread_cpu_s();
  const pid_t child = fork_pinned(control.get(), [&] {
    Item<N> item{};
    for (std::uint64_t seq = 0; !control->stop.load(std::memory_order_relaxed); ++seq) {
      std::memcpy(item.bytes.data(), &seq, sizeof(seq));
      while (!queue->push(item)) {
        if (control->stop.load(std::memory_order_relaxed)) return;
        cpu_relax();
      }
    }
  });
  alignas(64) std::array<std::byte, N> sink{};
  std::uint64_t expected = 0;
  bool bad = false;
  auto take = [&](const std::byte* data) {
    std::memcpy(sink.data(), data, N);
    std::uint64_t seq;
    std::memcpy(&seq, sink.data(), sizeof(seq));
    bad |= seq != expected;
    ++expected;
  };
  for (auto _ : state) {
    const std::uint64_t end = expected + kItemsPerIteration;
    while (expected < end) {
      if (queue->consume_all(take) == 0) cpu_relax();
    }
  }
  benchmark::DoNotOptimize(sink);
  const double own_cpu = thread_cpu_s() - cpu_start;
  control->stop.store(true);
  ::waitpid(child, nullptr, 0);
  pin_to_cpu(0);
  // report_cpu_shares names the timed thread "producer": here it is the consumer.
  state.counters["consumer_cpu"] = own_cpu / (wall_s() - wall_start);
  state.counters["producer_cpu"] = control->peer_cpu_share;
  if (bad) state.SkipWithError("consumer saw items out of order");
  set_items(state, N);
}

/// Ping-pong between the benchmark thread and a fork()ed echo process.
template <class Queue, std::size_t N>
void BM_RoundTripProcess(benchmark::State& state) {
  auto ping_owner = std::make_unique<Queue>();
  auto pong_owner = std::make_unique<Queue>();
  Queue* ping = ping_owner.get();
  Queue* pong = pong_owner.get();
  SharedControl control;
  const double wall_start = wall_s();
  const double cpu_start = thread_cpu_s();
  const pid_t child =
      fork_pinned(control.get(), [&] { echo_until_stopped<Queue, N>(ping, pong, control.get()); });
  ping_pong<Queue, N>(state, ping, pong);
  const double own_cpu = thread_cpu_s() - cpu_start;
  control->stop.store(true);
  ::waitpid(child, nullptr, 0);
  pin_to_cpu(0);
  report_cpu_shares(state, own_cpu, wall_start, *control.get());
}

// ---- registration -------------------------------------------------------------------------------

/// A lidar batch as the daemon commits it: the SICK TiM layout of config/emulated-lidars.yaml
/// (811 beams) is batch_bytes(811) = 48 + 811 * 12 bytes, in the reference config's ring of 16
/// slots of 32768 bytes (sensors[].ring).
constexpr std::size_t kLidarBatchBytes = safetrack::batch_bytes(811);
constexpr std::size_t kLidarSlotBytes = 32768;
constexpr std::size_t kLidarCapacity = 16;
template <std::size_t N, std::size_t S = N, std::size_t C = kCapacity>
using LidarShmRing = ShmRingQueue<kLidarBatchBytes, kLidarSlotBytes, kLidarCapacity>;
template <std::size_t N, std::size_t S = N, std::size_t C = kCapacity>
using LidarBoost = BoostQueue<kLidarBatchBytes, kLidarBatchBytes, kLidarCapacity>;
template <std::size_t N, std::size_t S = N, std::size_t C = kCapacity>
using LidarBoostShared = BoostSharedQueue<kLidarBatchBytes, kLidarBatchBytes, kLidarCapacity>;

double stat_min(const std::vector<double>& v) {
  return *std::min_element(v.begin(), v.end());
}
double stat_max(const std::vector<double>& v) {
  return *std::max_element(v.begin(), v.end());
}

template <class B>
B* configure(B* bench) {
  return bench->UseRealTime()
      ->ReportAggregatesOnly(true)
      ->ComputeStatistics("min", stat_min)
      ->ComputeStatistics("max", stat_max);
}

#define SAFETRACK_THROUGHPUT(QUEUE, N, STYLE, LABEL)                                        \
  configure(benchmark::RegisterBenchmark("Throughput/" LABEL,                               \
                                         BM_Throughput<QUEUE<N>, N, ConsumerStyle::STYLE>)) \
      ->MinTime(0.5)

#define SAFETRACK_ROUNDTRIP(QUEUE, N, LABEL) \
  configure(benchmark::RegisterBenchmark("RoundTrip/" LABEL, BM_RoundTrip<QUEUE<N>, N>))

const bool registered = [] {
  SAFETRACK_THROUGHPUT(ShmRingQueue, 8, kBatch, "batch/8B/ShmRing");
  SAFETRACK_THROUGHPUT(BoostQueue, 8, kBatch, "batch/8B/boost_spsc");
  SAFETRACK_THROUGHPUT(ShmRingQueue, 8, kPop, "pop/8B/ShmRing");
  SAFETRACK_THROUGHPUT(BoostQueue, 8, kPop, "pop/8B/boost_spsc");
  SAFETRACK_THROUGHPUT(ShmRingQueue, 1024, kBatch, "batch/1KiB/ShmRing");
  SAFETRACK_THROUGHPUT(BoostQueue, 1024, kBatch, "batch/1KiB/boost_spsc");
  SAFETRACK_THROUGHPUT(ShmRingQueue, 1024, kPop, "pop/1KiB/ShmRing");
  SAFETRACK_THROUGHPUT(BoostQueue, 1024, kPop, "pop/1KiB/boost_spsc");
  SAFETRACK_ROUNDTRIP(ShmRingQueue, 8, "8B/ShmRing");
  SAFETRACK_ROUNDTRIP(BoostQueue, 8, "8B/boost_spsc");
  SAFETRACK_ROUNDTRIP(ShmRingQueue, 1024, "1KiB/ShmRing");
  SAFETRACK_ROUNDTRIP(BoostQueue, 1024, "1KiB/boost_spsc");
  // The daemon's lidar ring: one full TiM batch per item, its real slot size and capacity.
  SAFETRACK_THROUGHPUT(LidarShmRing, kLidarBatchBytes, kBatch, "batch/lidar/ShmRing");
  SAFETRACK_THROUGHPUT(LidarBoost, kLidarBatchBytes, kBatch, "batch/lidar/boost_spsc");
  SAFETRACK_ROUNDTRIP(LidarShmRing, kLidarBatchBytes, "lidar/ShmRing");
  SAFETRACK_ROUNDTRIP(LidarBoost, kLidarBatchBytes, "lidar/boost_spsc");
  // Across processes: a fork()ed producer (or echo), as with a separate driver process.
  configure(benchmark::RegisterBenchmark("ProcessThroughput/batch/8B/ShmRing",
                                         BM_ThroughputProcess<ShmRingQueue<8>, 8>))
      ->MinTime(0.5);
  configure(benchmark::RegisterBenchmark("ProcessThroughput/batch/8B/boost_spsc",
                                         BM_ThroughputProcess<BoostSharedQueue<8>, 8>))
      ->MinTime(0.5);
  configure(benchmark::RegisterBenchmark("ProcessThroughput/batch/lidar/ShmRing",
                                         BM_ThroughputProcess<LidarShmRing<0>, kLidarBatchBytes>))
      ->MinTime(0.5);
  configure(
      benchmark::RegisterBenchmark("ProcessThroughput/batch/lidar/boost_spsc",
                                   BM_ThroughputProcess<LidarBoostShared<0>, kLidarBatchBytes>))
      ->MinTime(0.5);
  configure(benchmark::RegisterBenchmark("ProcessRoundTrip/8B/ShmRing",
                                         BM_RoundTripProcess<ShmRingQueue<8>, 8>));
  configure(benchmark::RegisterBenchmark("ProcessRoundTrip/8B/boost_spsc",
                                         BM_RoundTripProcess<BoostSharedQueue<8>, 8>));
  configure(benchmark::RegisterBenchmark("ProcessRoundTrip/lidar/ShmRing",
                                         BM_RoundTripProcess<LidarShmRing<0>, kLidarBatchBytes>));
  configure(
      benchmark::RegisterBenchmark("ProcessRoundTrip/lidar/boost_spsc",
                                   BM_RoundTripProcess<LidarBoostShared<0>, kLidarBatchBytes>));
  return true;
}();

}  // namespace

int main(int argc, char** argv) {
  // Defaults for this program (a flag on the command line wins): 5 repetitions, run in random
  // order so that a burst of load from other processes spreads over both queues instead of
  // hitting all repetitions of one.
  std::vector<char*> args(argv, argv + argc);
  std::string repetitions = "--benchmark_repetitions=5";
  std::string interleave = "--benchmark_enable_random_interleaving=true";
  const auto given = [&](std::string_view flag) {
    return std::any_of(args.begin() + 1, args.end(),
                       [&](const char* a) { return std::string_view(a).starts_with(flag); });
  };
  if (!given("--benchmark_repetitions")) {
    args.insert(args.begin() + 1, repetitions.data());
  }
  if (!given("--benchmark_enable_random_interleaving")) {
    args.insert(args.begin() + 1, interleave.data());
  }
  int count = static_cast<int>(args.size());
  args.push_back(nullptr);

  const bool pinned = pin_to_cpu(0);
  benchmark::AddCustomContext(
      "cpu_pinning", pinned ? "producer cpu0, consumer cpu1" : "unavailable (threads float)");
  benchmark::AddCustomContext("queue_capacity", std::to_string(kCapacity));
  benchmark::Initialize(&count, args.data());
  if (benchmark::ReportUnrecognizedArguments(count, args.data())) {
    return 1;
  }
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
