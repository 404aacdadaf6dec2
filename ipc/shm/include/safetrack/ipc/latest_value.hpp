#pragma once
// LatestValue<T>: a wait-free single-producer single-consumer "latest value" handoff (a triple
// buffer), for inputs where only the newest sample matters: odometry, joint states and the plan
// go from the DDS input thread to the fusion thread and to each depth camera's thread.
//
// Three slots: one the producer writes, one the consumer reads, one in the middle. publish()
// swaps the written slot with the middle one and marks it fresh; take() swaps the middle one
// with the read slot if it is fresh. Neither side ever waits for the other or copies while the
// other can touch the slot, and a slow consumer only skips values. Both calls are one atomic
// exchange; T is never allocated after construction (T's own buffers are reused).
//
// A ring (ShmRing) would keep every sample; here an older sample is worth nothing once a newer
// one exists, and a plan of 1024 points should not be copied twice per handoff. That is also why
// this is not ipc::can::LatestValue (the CAN link's seqlock slot): a seqlock read copies the
// whole value through the stack and may give up under contention, fine for the small CAN
// command, not for a 32 KiB plan; here the reader holds its slot in place and never fails.
#include <array>
#include <atomic>
#include <cstdint>

namespace safetrack::ipc {

template <typename T>
class LatestValue {
 public:
  LatestValue() = default;
  /// Every slot starts as a copy of `initial` (so T's buffers are sized once, here).
  explicit LatestValue(const T& initial) : slots_{initial, initial, initial} {}
  LatestValue(const LatestValue&) = delete;
  LatestValue& operator=(const LatestValue&) = delete;

  // Producer side (one thread).

  /// The slot to fill; its content is whatever was there (an old value), not the last published.
  T& write_slot() noexcept { return slots_[write_]; }
  /// Hands write_slot() to the consumer. Wait-free.
  void publish() noexcept {
    const std::uint8_t previous =
        middle_.exchange(static_cast<std::uint8_t>(write_ | kFresh), std::memory_order_acq_rel);
    write_ = previous & kIndexMask;
  }

  // Consumer side (one thread).

  /// Makes read() the newest published value if one arrived since the last take().
  /// @return true if read() changed. Wait-free.
  bool take() noexcept {
    if ((middle_.load(std::memory_order_relaxed) & kFresh) == 0) return false;
    const std::uint8_t previous = middle_.exchange(read_, std::memory_order_acq_rel);
    read_ = previous & kIndexMask;
    return true;
  }
  /// The value of the last successful take() (T's initial value before one).
  const T& read() const noexcept { return slots_[read_]; }

 private:
  static constexpr std::uint8_t kIndexMask = 0x3;
  static constexpr std::uint8_t kFresh = 0x4;

  std::array<T, 3> slots_{};
  // Producer and consumer indices live on their own cache lines.
  alignas(64) std::uint8_t write_{0};
  alignas(64) std::atomic<std::uint8_t> middle_{1};
  alignas(64) std::uint8_t read_{2};
};

}  // namespace safetrack::ipc
