#pragma once
// Hot path of ShmRing, inline so that producer and consumer loops compile to a few loads and
// stores. Included at the end of shm_ring.hpp; include that header, not this one.
//
// Memory-order summary (the only two synchronising pairs):
//   producer: write slot -> head.store(release)   ==>  consumer: head.load(acquire) -> read slot
//   consumer: read slot  -> tail.store(release)   ==>  producer: tail.load(acquire) -> reuse slot
// Everything else (counters, stamps, the private caches) is relaxed or not atomic at all: each is
// written by one side only and orders nothing.
#include <algorithm>
#include <atomic>
#include <cstring>
#include <type_traits>
#include <utility>

namespace safetrack::ipc {
inline void ShmRing::bump(std::atomic<std::uint64_t>& counter) noexcept {
  // Each counter has a single writer, so a relaxed load + store is exact and avoids a locked
  // read-modify-write on the hot path. Relaxed: monitors want the value, not an ordering.
  counter.store(counter.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
}

inline std::byte* ShmRing::claim_slot() noexcept {
  if (!can_produce_) [[unlikely]] {
    return nullptr;  // no producer role (or a moved-from handle): never touch the segment
  }
  const std::uint64_t head = producer_.head;
  // `>=` rather than `==`: a corrupted tail (ahead of head) then reads as "full" and the producer
  // drops instead of overwriting unread slots.
  if (head - producer_.tail_cache >= capacity_) {
    // The cache says full: look at the real consumer index. Acquire pairs with the consumer's
    // release store of tail, so its reads of the slot we are about to overwrite happen-before our
    // writes to it.
    producer_.tail_cache = header_->tail.load(std::memory_order_acquire);
    const std::uint64_t used = head - producer_.tail_cache;
    if (used >= capacity_) {
      if (used > capacity_) [[unlikely]] {
        // Impossible: the consumer never passes head nor falls more than capacity behind. The
        // shared indices were written by someone else; re-publish ours so that the consumer
        // resynchronises to it (and its tail becomes sane again), and drop this item.
        resync_producer();
      }
      bump(header_->dropped_full);
      return nullptr;
    }
  }
  return slot_at(head);
}

inline void ShmRing::publish(std::byte* slot, std::size_t bytes, MonoTimeNs stamp) noexcept {
  const detail::SlotHeader slot_header{static_cast<std::uint32_t>(bytes),
                                       static_cast<std::uint32_t>(producer_.head), stamp};
  std::memcpy(slot, &slot_header, sizeof(slot_header));
  const std::uint64_t next = producer_.head + 1;
  // Release: the slot header and payload written above are visible to a consumer whose acquire
  // load of head returns `next` (or later).
  header_->head.store(next, std::memory_order_release);
  producer_.head = next;
  producer_.claimed = false;
  // Relaxed: a monitoring stamp that orders nothing.
  header_->last_pushed_ns.store(stamp, std::memory_order_relaxed);
  // The doorbell (Dekker's pattern with the consumer's RingWaitSet::wait_until): bell += 1, then
  // read the consumer's announcement, both seq_cst. The consumer stores its announcement, then
  // reads bell and head, also seq_cst. In the single total order either the consumer's reads see
  // this bump (it does not sleep, or futex_waitv returns EAGAIN because the word changed) or our
  // read sees its announcement (and we wake it). A busy consumer costs one locked add, no
  // system call.
  header_->bell.fetch_add(1, std::memory_order_seq_cst);
  if (header_->consumer_waiting.load(std::memory_order_seq_cst) != 0) [[unlikely]] {
    wake_consumer();
  }
}

inline bool ShmRing::try_push(std::span<const std::byte> payload, MonoTimeNs stamp) noexcept {
  if (payload.size() > slot_bytes_) [[unlikely]] {
    if (can_produce_) {
      bump(header_->dropped_oversize);
    }
    return false;
  }
  std::byte* slot = claim_slot();
  if (slot == nullptr) {
    return false;
  }
  if (!payload.empty()) {
    std::memcpy(slot + detail::kSlotHeaderBytes, payload.data(), payload.size());
  }
  publish(slot, payload.size(), stamp);
  return true;
}

inline std::span<std::byte> ShmRing::try_claim() noexcept {
  std::byte* slot = claim_slot();
  if (slot == nullptr) {
    return {};
  }
  producer_.claimed = true;
  return {slot + detail::kSlotHeaderBytes, slot_bytes_};
}

inline void ShmRing::commit(std::size_t bytes, MonoTimeNs stamp) noexcept {
  if (!producer_.claimed) [[unlikely]] {
    return;  // commit without claim: nothing to publish
  }
  if (bytes > slot_bytes_) [[unlikely]] {
    producer_.claimed = false;
    bump(header_->dropped_oversize);
    return;
  }
  // The claimed slot is still free: the consumer never passes head, and head has not moved.
  publish(slot_at(producer_.head), bytes, stamp);
}

inline void ShmRing::heartbeat(MonoTimeNs now) noexcept {
  if (can_produce_) {
    header_->producer_heartbeat_ns.store(now, std::memory_order_relaxed);
  }
}

template <class F>
std::size_t ShmRing::consume_all(F&& f, std::size_t max_items) {
  using Payload = std::span<const std::byte>;
  constexpr bool kWithStamp = std::is_invocable_v<F&, Payload, MonoTimeNs>;
  static_assert(kWithStamp || std::is_invocable_v<F&, Payload>,
                "f must be callable as f(std::span<const std::byte>) or "
                "f(std::span<const std::byte>, MonoTimeNs)");
  if (!can_consume_ || max_items == 0) [[unlikely]] {
    return 0;
  }
  const std::uint64_t tail = consumer_.tail;
  std::uint64_t available = consumer_.head_cache - tail;
  if (available < max_items) {
    // The cache has fewer items than asked for: read the real producer index once. Acquire pairs
    // with the producer's release store of head, so every slot below it is fully written.
    const std::uint64_t head = header_->head.load(std::memory_order_acquire);
    if (head - tail > capacity_) [[unlikely]] {
      // Impossible for a sound producer (head behind our tail, or more than capacity ahead):
      // the index was written by someone else. Resynchronise instead of wedging.
      resync_consumer(head);
      return 0;
    }
    consumer_.head_cache = head;
    available = head - tail;
  }
  const std::uint64_t count = std::min<std::uint64_t>(available, max_items);
  if (count == 0) {
    // Only this side writes tail: a different value there is damage that would make the
    // producer see a full (or impossible) ring forever. One load of our own line.
    if (header_->tail.load(std::memory_order_relaxed) != tail) [[unlikely]] {
      repair_tail();
    }
    return 0;
  }
  MonoTimeNs last_stamp = 0;
  for (std::uint64_t i = 0; i < count; ++i) {
    const std::byte* slot = slot_at(tail + i);
    detail::SlotHeader slot_header;
    std::memcpy(&slot_header, slot, sizeof(slot_header));
    if (slot_header.size > slot_bytes_ ||
        slot_header.sequence_low != static_cast<std::uint32_t>(tail + i)) [[unlikely]] {
      // A size beyond the slot, or a slot of another lap (not written for this item): garbage.
      // Skipped and counted, never handed out.
      count_corrupt_slot();
      continue;
    }
    const Payload payload(slot + detail::kSlotHeaderBytes, slot_header.size);
    if constexpr (kWithStamp) {
      f(payload, slot_header.stamp_ns);
    } else {
      f(payload);
    }
    last_stamp = slot_header.stamp_ns;
  }
  // One publication for the whole batch. Release: our reads of these slots (inside f)
  // happen-before a producer acquire load that sees the new tail, so it never overwrites a slot
  // that is still being read.
  header_->tail.store(tail + count, std::memory_order_release);
  consumer_.tail = tail + count;
  if (last_stamp != 0) {
    header_->last_popped_ns.store(last_stamp, std::memory_order_relaxed);
  }
  return static_cast<std::size_t>(count);
}

template <class F>
bool ShmRing::try_pop(F&& f) {
  return consume_all(std::forward<F>(f), 1) == 1;
}

}  // namespace safetrack::ipc
