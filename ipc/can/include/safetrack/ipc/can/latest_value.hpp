#pragma once
// A lock-free latest-value slot (seqlock): writers overwrite, readers get the newest complete
// value. Neither side ever blocks on a mutex; a reader that keeps colliding with writes gives
// up after a bounded number of tries instead of spinning forever.
//
// The payload is copied through relaxed std::atomic words, with the fences of Boehm, "Can
// seqlocks get along with programming language memory models?" (MSPC 2012), so that the code
// is free of data races on every architecture and under ThreadSanitizer.
//
// For large values with one producer and one consumer (the robot's inputs, handed to the fusion
// thread) see ipc::LatestValue in ipc/shm: a triple buffer that hands slots over in place.
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <optional>
#include <type_traits>

namespace safetrack::ipc::can {

template <typename T>
class LatestValue {
  static_assert(std::is_trivially_copyable_v<T>, "LatestValue<T> copies T as raw words");
  static_assert(std::is_default_constructible_v<T>);

 public:
  /// Tries a reader makes before it reports "no consistent value".
  static constexpr int kMaxReadAttempts = 64;

  LatestValue() = default;
  LatestValue(const LatestValue&) = delete;
  LatestValue& operator=(const LatestValue&) = delete;

  /// Stores `value` as the newest one. Safe from several threads (writers exclude each other by
  /// taking the odd sequence number with a compare-exchange).
  void store(const T& value) noexcept {
    Words w{};
    std::memcpy(w.data, &value, sizeof(T));
    std::uint64_t seq = seq_.load(std::memory_order_relaxed);
    for (;;) {
      if ((seq & 1U) == 0 && seq_.compare_exchange_weak(seq, seq + 1, std::memory_order_acquire,
                                                        std::memory_order_relaxed)) {
        break;
      }
      seq = seq_.load(std::memory_order_relaxed);
    }
    std::atomic_thread_fence(std::memory_order_release);
    for (std::size_t i = 0; i < kWords; ++i) words_[i].store(w.data[i], std::memory_order_relaxed);
    seq_.store(seq + 2, std::memory_order_release);
  }

  /// The newest value, or nullopt if none was ever stored or no consistent copy could be taken
  /// within kMaxReadAttempts (a caller treats that as "no fresh value": fail-safe).
  std::optional<T> load() const noexcept {
    for (int attempt = 0; attempt < kMaxReadAttempts; ++attempt) {
      const std::uint64_t s1 = seq_.load(std::memory_order_acquire);
      if (s1 == 0) return std::nullopt;
      if (s1 & 1U) continue;
      Words w{};
      for (std::size_t i = 0; i < kWords; ++i) {
        w.data[i] = words_[i].load(std::memory_order_relaxed);
      }
      std::atomic_thread_fence(std::memory_order_acquire);
      if (seq_.load(std::memory_order_relaxed) == s1) {
        T value;
        std::memcpy(&value, w.data, sizeof(T));
        return value;
      }
    }
    return std::nullopt;
  }

  /// Number of completed stores.
  std::uint64_t stores() const noexcept { return seq_.load(std::memory_order_acquire) / 2; }

 private:
  static constexpr std::size_t kWords = (sizeof(T) + sizeof(std::uint64_t) - 1) / 8;
  struct Words {
    std::uint64_t data[kWords];
  };
  static_assert(std::atomic<std::uint64_t>::is_always_lock_free);

  alignas(64) std::atomic<std::uint64_t> seq_{0};
  std::atomic<std::uint64_t> words_[kWords]{};
};

}  // namespace safetrack::ipc::can
