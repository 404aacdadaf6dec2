#pragma once
// Byte layout of a ShmRing segment, shared by every process that maps it. Everything that lives in
// the segment is standard layout; plain fields are trivially copyable and every atomic is
// `is_always_lock_free` (a lock-based atomic would put a process-local mutex into shared memory).
// Positions are offsets from the segment base, never pointers: each process maps the segment at
// its own address.
//
//   offset 0                                                header_bytes (= slots offset, 896)
//   | identity | lifecycle | head+bell | tail | prod stats | cons stats | waiting | slot 0 | ... |
//   |<------------- 7 groups of 128 bytes ---------------------------------->|<- capacity * stride
//   ->|
//
//   slot i (at header_bytes + (seq & (capacity - 1)) * slot_stride):
//   +------------+----------------+-----------------+-----------------------------+---------+
//   | u32 size   | u32 seq_low    | i64 stamp_ns    | payload (size <= slot_bytes)| padding |
//   +------------+----------------+-----------------+-----------------------------+---------+
//   0            4                8                 16             slot_stride = 64-multiple
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <type_traits>

#include "safetrack/core/types.hpp"

namespace safetrack::ipc::detail {

/// Size of a cache line on the targets safetrack runs on (x86-64, aarch64). Slots are padded to a
/// multiple of it. (std::hardware_destructive_interference_size is avoided on purpose: GCC warns
/// that its value may change between compiler flags, and this layout is an ABI between processes.)
inline constexpr std::size_t kCacheLineBytes = 64;
/// Alignment of each written-by-one-side group in the header: two lines, because the adjacent-line
/// prefetcher fetches lines in 128-byte pairs and would otherwise couple neighbouring groups.
inline constexpr std::size_t kGroupAlignBytes = 128;

/// "SSTRRNG1" read as a little-endian u64.
inline constexpr std::uint64_t kSegmentMagic = 0x31474E5252545353ULL;
/// Bumped on any change of this file's layout; attach refuses other versions.
/// 2: the doorbell (SegmentHeader::bell, SegmentHeader::consumer_waiting).
/// 3: SlotHeader::sequence_low (was reserved, 0), the index_resyncs counters.
inline constexpr std::uint32_t kLayoutVersion = 3;

/// Lifecycle of a segment (SegmentHeader::state).
enum class SegmentState : std::uint32_t {
  kReady = 1,    ///< initialised; producer and consumer may attach
  kRetired = 2,  ///< the owner unlinked it (or a new owner replaced it): attached peers re-attach
};

/// Start of every slot. The producer writes it before publishing the slot.
struct SlotHeader {
  std::uint32_t size;  ///< payload bytes, <= slot_bytes
  /// Low 32 bits of the item's sequence number (the head before its commit): the consumer skips
  /// a slot whose number is not the one it expects (a stale slot behind a forged head).
  std::uint32_t sequence_low;
  MonoTimeNs stamp_ns;  ///< stamp given to push/commit
};
inline constexpr std::size_t kSlotHeaderBytes = sizeof(SlotHeader);
/// Payloads start at this alignment (the slot is line-aligned, the header 16 bytes).
inline constexpr std::size_t kPayloadAlignBytes = 16;
static_assert(kSlotHeaderBytes == 16);
static_assert(kSlotHeaderBytes % kPayloadAlignBytes == 0);
static_assert(std::is_trivially_copyable_v<SlotHeader> && std::is_standard_layout_v<SlotHeader>);

/// The header at offset 0 of the segment. Each group is written by one side only.
struct SegmentHeader {
  // ---- group 0: identity. Written by the creator before `magic` is published (release store),
  // then never changed. The fields up to owner_start_time are a stable prefix across layout
  // versions, so that create() can tell whether the owner of a segment of another version lives.
  std::atomic<std::uint64_t> magic;  ///< kSegmentMagic once the segment is initialised
  std::uint32_t layout_version;      ///< kLayoutVersion
  std::uint32_t header_bytes;        ///< sizeof(SegmentHeader) = offset of slot 0
  std::int32_t owner_pid;            ///< pid of the creating process
  std::uint32_t reserved0;
  std::uint64_t owner_start_time;  ///< its start time, clock ticks since boot (/proc/pid/stat #22)
  std::uint64_t slot_bytes;        ///< largest payload a slot carries
  std::uint64_t slot_stride;       ///< bytes from one slot to the next (64-multiple)
  std::uint64_t capacity;          ///< number of slots, a power of two
  std::uint64_t segment_bytes;     ///< header_bytes + capacity * slot_stride

  // ---- group 1: lifecycle (cold). Written at create/attach/detach.
  alignas(kGroupAlignBytes) std::atomic<std::uint32_t> state;  ///< SegmentState
  std::uint32_t reserved1;
  MonoTimeNs created_ns;                      ///< CLOCK_MONOTONIC at creation
  std::atomic<std::uint64_t> producer_claim;  ///< claim word of the attached producer, 0 if none
  std::atomic<std::uint64_t> consumer_claim;  ///< claim word of the attached consumer, 0 if none

  // ---- group 2: producer index, written by the producer only. Counts items ever committed
  // (never masked, a u64 does not wrap in practice), so it is also the `pushed` counter.
  alignas(kGroupAlignBytes) std::atomic<std::uint64_t> head;
  /// The doorbell: a 32-bit futex word (shared futex: the segment is MAP_SHARED in every
  /// process), bumped after every head store. A consumer sleeps on it (futex_waitv) after it
  /// announced itself in consumer_waiting; the producer wakes it only then. Wraps (only equality
  /// matters). On the head's line: the producer writes both, the consumer reads both.
  std::atomic<std::uint32_t> bell;

  // ---- group 3: consumer index, written by the consumer only. Items ever released (`popped`).
  alignas(kGroupAlignBytes) std::atomic<std::uint64_t> tail;

  // ---- group 4: producer status, written by the producer only, read by monitors.
  alignas(kGroupAlignBytes) std::atomic<std::uint64_t> dropped_full;
  std::atomic<std::uint64_t> dropped_oversize;
  std::atomic<MonoTimeNs> last_pushed_ns;
  std::atomic<MonoTimeNs> producer_heartbeat_ns;
  /// Times the producer found the shared tail impossible (ahead of its head, or more than
  /// capacity behind) and re-published its head instead of trusting it.
  std::atomic<std::uint64_t> producer_resyncs;

  // ---- group 5: consumer status, written by the consumer only, read by monitors.
  alignas(kGroupAlignBytes) std::atomic<MonoTimeNs> last_popped_ns;
  std::atomic<std::uint64_t> corrupt_slots;  ///< slots skipped: size or sequence impossible
  /// Times the consumer found the shared head impossible (behind its tail, or more than capacity
  /// ahead) and resynchronised to it, or repaired a shared tail that was not its own.
  std::atomic<std::uint64_t> consumer_resyncs;

  // ---- group 6: the consumer's announcement, written by the consumer only (when it starts and
  // ends a wait), read by the producer on every commit: its own line, so that a busy consumer's
  // tail stores do not take it away from the producer's cache.
  alignas(kGroupAlignBytes) std::atomic<std::uint32_t> consumer_waiting;  ///< 1: may sleep on bell
};

static_assert(std::is_standard_layout_v<SegmentHeader>);
static_assert(std::atomic<std::uint64_t>::is_always_lock_free);
static_assert(std::atomic<std::uint32_t>::is_always_lock_free);
static_assert(std::atomic<MonoTimeNs>::is_always_lock_free);
// A 64-bit atomic load must be a plain load: RingStatusView reads these through a PROT_READ
// mapping, where a CAS-based load (as 128-bit atomics use) would fault.
static_assert(sizeof(std::atomic<std::uint64_t>) == sizeof(std::uint64_t));
static_assert(offsetof(SegmentHeader, segment_bytes) + sizeof(std::uint64_t) <= kCacheLineBytes,
              "the identity group must fit in one line");
static_assert(offsetof(SegmentHeader, head) % kGroupAlignBytes == 0);
static_assert(offsetof(SegmentHeader, tail) - offsetof(SegmentHeader, head) >= kGroupAlignBytes);
static_assert(sizeof(SegmentHeader) == 7 * kGroupAlignBytes);
static_assert(offsetof(SegmentHeader, bell) % 4 == 0, "a futex word is 4-byte aligned");
static_assert(sizeof(SegmentHeader) % kCacheLineBytes == 0, "slot 0 must start on a line");

/// Offset (in bytes) of the stable identity prefix's end: enough to judge owner liveness.
inline constexpr std::size_t kIdentityPrefixBytes =
    offsetof(SegmentHeader, owner_start_time) + sizeof(std::uint64_t);

/// Limits that keep every size computation far from overflow.
inline constexpr std::uint64_t kMaxSlotBytes = std::uint64_t{1} << 24;  // 16 MiB per item
inline constexpr std::uint64_t kMaxCapacity = std::uint64_t{1} << 20;   // 1 Mi slots
inline constexpr std::uint64_t kMaxSegmentBytes = std::uint64_t{1} << 32;

constexpr std::uint64_t round_up(std::uint64_t value, std::uint64_t multiple) {
  return (value + multiple - 1) / multiple * multiple;
}
constexpr bool is_power_of_two(std::uint64_t value) {
  return value != 0 && (value & (value - 1)) == 0;
}
/// Slot stride for a payload limit: header + payload, padded to whole cache lines.
constexpr std::uint64_t slot_stride_for(std::uint64_t slot_bytes) {
  return round_up(kSlotHeaderBytes + slot_bytes, kCacheLineBytes);
}
/// Bytes of a whole segment; callers keep slot_bytes/capacity within the limits above.
constexpr std::uint64_t segment_bytes_for(std::uint64_t slot_bytes, std::uint64_t capacity) {
  return sizeof(SegmentHeader) + capacity * slot_stride_for(slot_bytes);
}

/// Word stored in producer_claim / consumer_claim: pid in the high half, low 32 bits of the start
/// time in the low half (enough to tell a reused pid).
constexpr std::uint64_t claim_word(std::int32_t pid, std::uint64_t start_time) {
  return (std::uint64_t{static_cast<std::uint32_t>(pid)} << 32) | (start_time & 0xFFFFFFFFULL);
}
constexpr std::int32_t claim_pid(std::uint64_t word) {
  return static_cast<std::int32_t>(word >> 32);
}
constexpr std::uint64_t claim_start_low(std::uint64_t word) {
  return word & 0xFFFFFFFFULL;
}

}  // namespace safetrack::ipc::detail
