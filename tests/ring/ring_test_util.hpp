#pragma once
// Helpers shared by the ring tests: unique segment names, a deterministic variable-length payload
// with a checksum, and the monotonic clock.
#include <gtest/gtest.h>
#include <sys/mman.h>
#include <time.h>
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <span>
#include <string>
#include <thread>

#include "safetrack/core/types.hpp"

namespace safetrack::ipc::test {

inline MonoTimeNs now_ns() {
  timespec now{};
  ::clock_gettime(CLOCK_MONOTONIC, &now);
  return static_cast<MonoTimeNs>(now.tv_sec) * 1'000'000'000 + now.tv_nsec;
}

/// A segment name unique to this process and test; unlinks the name when it goes out of scope so
/// that a failing test leaves nothing behind in /dev/shm.
class ShmName {
 public:
  explicit ShmName(std::string_view suffix = {}) {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    name_ = "/safetrack_ringtest_" + std::to_string(::getpid()) + "_" +
            (info != nullptr ? std::string(info->name()) : std::string("none")) +
            std::string(suffix);
    for (char& c : name_) {
      if (c == '/' && &c != name_.data()) {
        c = '_';  // parameterised test names contain '/'
      }
    }
    ::shm_unlink(name_.c_str());
  }
  ~ShmName() { ::shm_unlink(name_.c_str()); }
  ShmName(const ShmName&) = delete;
  ShmName& operator=(const ShmName&) = delete;
  const std::string& str() const { return name_; }
  const char* c_str() const { return name_.c_str(); }

 private:
  std::string name_;
};

/// SplitMix64: a fast, well-mixed function of its input.
constexpr std::uint64_t mix(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

/// Test payload: [u64 sequence][filler bytes][u64 checksum of everything before it].
inline constexpr std::size_t kMinPayloadBytes = 16;

/// Length of item `sequence`, in [kMinPayloadBytes, max_bytes].
constexpr std::size_t payload_bytes_for(std::uint64_t sequence, std::size_t max_bytes) {
  return kMinPayloadBytes +
         static_cast<std::size_t>(mix(sequence) % (max_bytes - kMinPayloadBytes + 1));
}

inline std::uint64_t checksum(const std::byte* data, std::size_t bytes) {
  std::uint64_t sum = 0xCBF29CE484222325ULL;
  std::size_t i = 0;
  for (; i + 8 <= bytes; i += 8) {
    std::uint64_t word;
    std::memcpy(&word, data + i, 8);
    sum = (sum ^ word) * 0x100000001B3ULL;
  }
  for (; i < bytes; ++i) {
    sum = (sum ^ static_cast<std::uint64_t>(data[i])) * 0x100000001B3ULL;
  }
  return mix(sum);
}

/// Writes item `sequence` into `out` (at least payload_bytes_for(sequence, max) bytes) and
/// returns its length.
inline std::size_t make_payload(std::uint64_t sequence, std::size_t max_bytes,
                                std::span<std::byte> out) {
  const std::size_t bytes = payload_bytes_for(sequence, max_bytes);
  std::memcpy(out.data(), &sequence, 8);
  std::uint64_t state = sequence;
  std::size_t i = 8;
  for (; i + 8 <= bytes - 8; i += 8) {
    state = mix(state);
    std::memcpy(out.data() + i, &state, 8);
  }
  state = mix(state);
  for (std::size_t b = 0; i < bytes - 8; ++i, ++b) {
    out[i] = static_cast<std::byte>(state >> (8 * b));
  }
  const std::uint64_t sum = checksum(out.data(), bytes - 8);
  std::memcpy(out.data() + bytes - 8, &sum, 8);
  return bytes;
}

/// What a consumer learns from one received payload.
struct Checked {
  std::uint64_t sequence{0};
  bool length_ok{false};
  bool checksum_ok{false};
};

inline Checked check_payload(std::span<const std::byte> payload, std::size_t max_bytes) {
  Checked result;
  if (payload.size() < kMinPayloadBytes) {
    return result;
  }
  std::memcpy(&result.sequence, payload.data(), 8);
  result.length_ok = payload.size() == payload_bytes_for(result.sequence, max_bytes);
  std::uint64_t stored;
  std::memcpy(&stored, payload.data() + payload.size() - 8, 8);
  result.checksum_ok = stored == checksum(payload.data(), payload.size() - 8);
  return result;
}

/// Busy-wait step that yields now and then, so that two spinning threads stay polite on a small
/// shared machine.
class Backoff {
 public:
  void pause() {
    if (++spins_ >= 64) {
      spins_ = 0;
      std::this_thread::yield();
    }
  }
  void reset() { spins_ = 0; }

 private:
  int spins_{0};
};

/// Item count for stress tests: $SAFETRACK_RING_STRESS_ITEMS or `fallback`.
inline std::uint64_t stress_items(std::uint64_t fallback) {
  if (const char* text = std::getenv("SAFETRACK_RING_STRESS_ITEMS")) {
    const auto value = std::strtoull(text, nullptr, 10);
    if (value > 0) {
      return value;
    }
  }
  return fallback;
}

}  // namespace safetrack::ipc::test
