// ShmRing versus boost::lockfree::spsc_queue, same item sizes, same run:
//   * Throughput: a producer thread (CPU 0) pushes items into a 1024-slot queue as fast as it can,
//     retrying on full; a consumer thread (CPU 1) copies every item out. Two consumer styles:
//     "batch" (consume_all on both queues) and "pop" (one item per call, as rigtorp's benchmark).
//   * Round trip: ping-pong of one item through two queues between the two threads.
// Items: 8 bytes (rigtorp's int benchmark) and 1 KiB (a sensor-batch slot).
// Run (not sanitized):  bench_ring --benchmark_repetitions=5   (repetitions are also the default)
#include <benchmark/benchmark.h>
#include <pthread.h>
#include <sched.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <boost/lockfree/spsc_queue.hpp>
#include <cstdio>
#include <cstring>
#include <optional>
#include <string>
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

template <std::size_t N>
class ShmRingQueue {
 public:
  ShmRingQueue() {
    static std::atomic<int> counter{0};
    const std::string name = "/safetrack_bench_ring_" + std::to_string(::getpid()) + "_" +
                             std::to_string(counter.fetch_add(1));
    CreateOptions options;
    options.role = Role::kProducerConsumer;
    auto ring = ShmRing::create(name, N, kCapacity, options);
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

template <std::size_t N>
class BoostQueue {
 public:
  bool push(const Item<N>& item) { return queue_.push(item); }
  template <class F>
  std::size_t consume_all(F& f) {
    auto call = [&](const Item<N>& item) { f(item.bytes.data()); };
    return queue_.consume_all(call);
  }
  template <class F>
  bool pop_one(F& f) {
    auto call = [&](const Item<N>& item) { f(item.bytes.data()); };
    return queue_.consume_one(call);
  }

 private:
  boost::lockfree::spsc_queue<Item<N>> queue_{kCapacity};
};

enum class ConsumerStyle { kBatch, kPop };

// ---- throughput ---------------------------------------------------------------------------------

template <class Queue, std::size_t N, ConsumerStyle kStyle>
void BM_Throughput(benchmark::State& state) {
  auto queue = std::make_unique<Queue>();
  std::atomic<std::uint64_t> consumed{0};  // progress, published by the consumer now and then
  std::atomic<bool> stop{false};
  std::atomic<bool> consumer_bad{false};

  std::thread consumer([&] {
    pin_to_cpu(1);
    alignas(64) std::array<std::byte, N> sink{};
    std::uint64_t expected = 0;
    std::uint64_t published = 0;
    auto take = [&](const std::byte* data) {
      std::memcpy(sink.data(), data, N);  // the consumer copies every item out
      std::uint64_t seq;
      std::memcpy(&seq, sink.data(), sizeof(seq));
      if (seq != expected) {
        consumer_bad.store(true, std::memory_order_relaxed);
      }
      ++expected;
    };
    while (!stop.load(std::memory_order_relaxed)) {
      const std::size_t got =
          kStyle == ConsumerStyle::kBatch ? queue->consume_all(take) : queue->pop_one(take);
      // Publish progress rarely (every 4096 items) or when idle, so the counter itself does not
      // add a shared-line write per item.
      if ((got == 0 && published != expected) || expected - published >= 4096) {
        published = expected;
        consumed.store(expected, std::memory_order_release);
      }
      if (got == 0) {
        cpu_relax();
      }
    }
    benchmark::DoNotOptimize(sink);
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
    while (consumed.load(std::memory_order_acquire) < seq) {
      cpu_relax();
    }
  }
  stop.store(true);
  consumer.join();
  if (consumer_bad.load()) {
    state.SkipWithError("consumer saw items out of order");
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * kItemsPerIteration));
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * kItemsPerIteration * N));
}

// ---- round trip ---------------------------------------------------------------------------------

template <class Queue, std::size_t N>
void BM_RoundTrip(benchmark::State& state) {
  auto ping = std::make_unique<Queue>();
  auto pong = std::make_unique<Queue>();
  std::atomic<bool> stop{false};

  std::thread echo([&] {
    pin_to_cpu(1);
    Item<N> item{};
    auto take = [&](const std::byte* data) { std::memcpy(item.bytes.data(), data, N); };
    while (!stop.load(std::memory_order_relaxed)) {
      if (ping->pop_one(take)) {
        while (!pong->push(item)) {
          cpu_relax();
        }
      } else {
        cpu_relax();
      }
    }
  });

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
  stop.store(true);
  echo.join();
  std::uint64_t last;
  std::memcpy(&last, back.bytes.data(), sizeof(last));
  if (seq > 0 && last != seq - 1) {
    state.SkipWithError("echo returned the wrong item");
  }
}

// ---- registration -------------------------------------------------------------------------------

double stat_min(const std::vector<double>& v) { return *std::min_element(v.begin(), v.end()); }
double stat_max(const std::vector<double>& v) { return *std::max_element(v.begin(), v.end()); }

template <class B>
B* configure(B* bench) {
  return bench->UseRealTime()
      ->Repetitions(5)
      ->ReportAggregatesOnly(true)
      ->ComputeStatistics("min", stat_min)
      ->ComputeStatistics("max", stat_max);
}

#define SAFETRACK_THROUGHPUT(QUEUE, N, STYLE, LABEL)                                  \
  configure(benchmark::RegisterBenchmark("Throughput/" LABEL,                          \
                                         BM_Throughput<QUEUE<N>, N, ConsumerStyle::STYLE>)) \
      ->MinTime(1.0)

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
  return true;
}();

}  // namespace

int main(int argc, char** argv) {
  const bool pinned = pin_to_cpu(0);
  benchmark::AddCustomContext("cpu_pinning", pinned ? "producer cpu0, consumer cpu1"
                                                    : "unavailable (threads float)");
  benchmark::AddCustomContext("queue_capacity", std::to_string(kCapacity));
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) {
    return 1;
  }
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
