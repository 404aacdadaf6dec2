#pragma once
// ShmRing: a bounded, lock-free single-producer/single-consumer ring of variable-sized items in a
// POSIX shared-memory segment, for moving sensor batches between processes (or threads).
//
//   producer process                 /dev/shm/<name>                   consumer process (daemon)
//   try_push / try_claim+commit -->  [header | slot | slot | ...]  -->  consume_all / try_pop
//                                            ^ RingStatusView (monitor, read-only mapping)
//
// Properties: shm-usable, 1:1, lock-free (and wait-free per call), bounded, overflow = the
// producer drops the new item and counts it (it never blocks and never overwrites).
//
// Index arithmetic. head and tail count items ever committed/released (u64, never wrap in
// practice); the slot of item s is s & (capacity - 1):
//
//          tail (consumer)           head (producer)
//            v                         v
//   slots: [ . | x | x | x | x | x | . | . ]     x = committed, not yet released
//   head - tail == 0         -> empty
//   head - tail == capacity  -> full: try_push returns false, dropped_full += 1
//
// Each side keeps a private cached copy of the other side's index in its process-local handle,
// and reads the shared index only when the cache says full (producer) or empty (consumer). So in
// steady state the sides touch each other's cache line once per "lap" of the cache, not per item.
//
// Thread-safety in one line per method (hoofs style):
//   @concurrent producer: exactly one thread of one process at a time uses the producer methods.
//   @concurrent consumer: exactly one thread of one process at a time uses the consumer methods.
//   A handle of Role::kProducerConsumer may be used by one producer thread and one consumer
//   thread at the same time (each touches only its own half of the handle).
#include <sys/types.h>

#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "safetrack/core/expected.hpp"
#include "safetrack/core/types.hpp"
#include "safetrack/ipc/detail/shm_ring_layout.hpp"
#include "safetrack/ipc/ring_error.hpp"

namespace safetrack::ipc {

/// Which side(s) of the ring a handle plays. Each side may be held by one live process at a
/// time; attach refuses a second one (RingErrc::kRoleTaken) and takes over a dead one's claim.
enum class Role : std::uint8_t {
  kProducer = 1,
  kConsumer = 2,
  kProducerConsumer = 3,  ///< both sides in one process, used from two threads
};

/// Options of ShmRing::create.
struct CreateOptions {
  Role role{Role::kConsumer};    ///< side(s) the creator plays (the daemon usually consumes)
  bool unlink_on_destroy{true};  ///< unlink the name (and retire the segment) on destruction
  bool lock_memory{false};       ///< mlock the mapping; failure is reported, not fatal
  /// Permission bits of the new segment, set exactly (fchmod: the umask does not apply). Write
  /// bits for group or others are refused (kUnsafePermissions): attach refuses such segments.
  mode_t mode{0640};
  /// Group given to the new segment when a group of this name exists and this process may give
  /// it (a member, or root); otherwise the creator's group stays. Empty: the creator's group.
  /// access_note() says which.
  std::string group{"safetrack"};
  /// An existing segment whose owner process looks alive is still stale when its newest sign of
  /// life (producer heartbeat, last commit, creation) is older than this, or lies in the future:
  /// a header may claim any live pid (pid 1), but it cannot keep beating. 0: judge by the pid
  /// (and its start time and user) only.
  MonoTimeNs stale_after_ns{5'000'000'000};
};

/// Options of ShmRing::attach.
struct AttachOptions {
  bool lock_memory{false};  ///< mlock the mapping; failure is reported, not fatal
  /// The user the segment must belong to; (uid_t)-1: this process's effective uid. A segment of
  /// another user, or one writable by group or others, is refused (kForeignOwner,
  /// kUnsafePermissions): whoever else can write it controls what the consumer reads.
  uid_t expected_uid{static_cast<uid_t>(-1)};
};

/// Counters and stamps of a ring, as a monitor sees them. Read field by field without a lock:
/// each value is exact, their combination approximate (the ring moves while it is read).
struct RingStatus {
  std::uint64_t pushed{0};              ///< items committed (the producer index)
  std::uint64_t popped{0};              ///< items released by the consumer (the consumer index)
  std::uint64_t depth{0};               ///< pushed - popped: items waiting
  std::uint64_t dropped_full{0};        ///< pushes/claims refused because the ring was full
  std::uint64_t dropped_oversize{0};    ///< pushes/commits refused: payload > slot_bytes
  std::uint64_t corrupt_slots{0};       ///< slots skipped: size > slot_bytes or wrong sequence
  std::uint64_t producer_resyncs{0};    ///< impossible shared tail seen by the producer
  std::uint64_t consumer_resyncs{0};    ///< impossible shared head (or foreign tail) seen
  MonoTimeNs last_pushed_ns{0};         ///< stamp of the newest committed item, 0 if none
  MonoTimeNs last_popped_ns{0};         ///< stamp of the newest released item, 0 if none
  MonoTimeNs producer_heartbeat_ns{0};  ///< last ShmRing::heartbeat() stamp, 0 if never
  MonoTimeNs created_ns{0};             ///< CLOCK_MONOTONIC when the segment was created
  std::uint64_t slot_bytes{0};
  std::uint64_t capacity{0};
  pid_t owner_pid{0};            ///< creator
  pid_t producer_pid{0};         ///< attached producer, 0 if none
  pid_t consumer_pid{0};         ///< attached consumer, 0 if none
  bool retired{false};           ///< the owner has unlinked or replaced the segment
  bool consumer_waiting{false};  ///< the consumer announced it may sleep on the doorbell
  std::uint32_t doorbell{0};     ///< the doorbell word (commits, modulo 2^32)
};

/// Handle on one ring segment. Move-only RAII: the creator unlinks the name on destruction
/// (CreateOptions::unlink_on_destroy), attachers only unmap. A handle copied into a fork()ed child
/// never unlinks or releases its parent's claims.
class ShmRing {
 public:
  /// Consumes every pending item in one call (consume_all's default).
  static constexpr std::size_t kAllPending = std::numeric_limits<std::size_t>::max();

  /// Creates the segment `name` ("/name") with `capacity` slots of up to `slot_bytes` payload
  /// bytes, mode CreateOptions::mode (0640) and group CreateOptions::group (`safetrack`) when it
  /// exists. An existing segment of that name is judged by its file first: another user's file is
  /// removed if this process may (else kForeignOwner, naming the path); our own file that group or
  /// others may write is stale. Then by its header: garbage (short, wrong magic), an owner
  /// process that is dead, has another start time, runs as another user than the file's, or
  /// whose segment shows no sign of life within CreateOptions::stale_after_ns, is stale. A stale
  /// segment is retired, unlinked and replaced, and replaced_stale()/stale_reason() say so. An
  /// owner that lives and beats makes create refuse (kOwnerAlive).
  /// @concurrent not concurrent with another create() of the same name (the loser of such a race
  ///             may take the winner's half-initialised segment for garbage).
  /// @return kInvalidName, kInvalidSlotSize, kInvalidCapacity, kUnsafePermissions (a mode others
  ///         may write), kOwnerAlive (message names the pid), kForeignOwner, kPermissionDenied or
  ///         kSystemError on failure. The daemon must treat any error as "this input is not
  ///         available".
  static Expected<ShmRing, RingError> create(std::string_view name, std::size_t slot_bytes,
                                             std::size_t capacity,
                                             const CreateOptions& options = {});

  /// Attaches to an existing segment as `role`, checking it against what the caller expects.
  /// @concurrent any thread, any time; safe against a concurrent producer and consumer.
  /// A segment of another user than AttachOptions::expected_uid, or one that group or others
  /// may write, is refused before its header is read.
  /// @return kInvalidName, kInvalidSlotSize, kInvalidCapacity (arguments or header), kNotFound,
  ///         kForeignOwner, kUnsafePermissions, kTruncated, kBadMagic, kBadVersion,
  ///         kCorruptHeader, kSlotSizeMismatch, kCapacityMismatch, kRetired, kRoleTaken,
  ///         kPermissionDenied or kSystemError.
  static Expected<ShmRing, RingError> attach(std::string_view name, Role role,
                                             std::size_t slot_bytes, std::size_t capacity,
                                             const AttachOptions& options = {});

  /// A ring in process-private memory (an anonymous mapping, no name in /dev/shm) for a producer
  /// and a consumer thread of this process: nothing outside the process can open, corrupt or
  /// squat it. Always Role::kProducerConsumer; `label` only names it in messages.
  /// @return kInvalidSlotSize, kInvalidCapacity or kSystemError on failure.
  static Expected<ShmRing, RingError> create_private(std::string_view label, std::size_t slot_bytes,
                                                     std::size_t capacity,
                                                     bool lock_memory = false);

  ShmRing(ShmRing&& other) noexcept;
  ShmRing& operator=(ShmRing&& other) noexcept;
  ShmRing(const ShmRing&) = delete;
  ShmRing& operator=(const ShmRing&) = delete;
  /// @concurrent not concurrent with any other method of this handle.
  ~ShmRing();

  // ---- producer ---------------------------------------------------------------------------

  /// Copies `payload` into the next slot and publishes it with `stamp`. Never blocks, never
  /// allocates.
  /// @concurrent producer only.
  /// @return false if the ring is full (dropped_full += 1) or payload.size() > slot_bytes()
  ///         (dropped_oversize += 1): the item is lost and the caller should count it as such.
  [[nodiscard]] bool try_push(std::span<const std::byte> payload, MonoTimeNs stamp) noexcept;

  /// Zero-copy push, step 1: the next free slot's payload area (slot_bytes() bytes, 16-byte
  /// aligned), or an empty span if the ring is full (dropped_full += 1). Nothing is visible to
  /// the consumer until commit(). Claiming again without commit returns the same slot.
  /// @concurrent producer only.
  [[nodiscard]] std::span<std::byte> try_claim() noexcept;

  /// Zero-copy push, step 2: publishes the claimed slot with `bytes` payload bytes. Without an
  /// outstanding claim this does nothing; bytes > slot_bytes() abandons the claim and counts
  /// dropped_oversize (both are caller bugs, handled without touching unclaimed memory). A
  /// try_push between try_claim and commit uses the claimed slot and ends the claim.
  /// @concurrent producer only.
  void commit(std::size_t bytes, MonoTimeNs stamp) noexcept;

  /// Records that the producer is alive even when it has nothing to push.
  /// @concurrent producer only.
  void heartbeat(MonoTimeNs now) noexcept;

  // ---- consumer ---------------------------------------------------------------------------

  /// Hands up to `max_items` pending items, oldest first, to `f` in one pass, then releases them
  /// all with a single store of the consumer index. `f` is called as
  /// f(std::span<const std::byte> payload) or f(std::span<const std::byte>, MonoTimeNs stamp); the
  /// span is valid only during the call. If f throws, no item of this call is released (they are
  /// handed again next time). f must not call back into this ring. Never allocates.
  /// @concurrent consumer only.
  /// A slot whose size exceeds slot_bytes, or that was not written for the item expected there,
  /// is released without calling f and counted (corrupt_slots_seen()). Impossible shared indices
  /// make the call resynchronise (index_resyncs_seen()) and return 0.
  /// @return the number of items released: handed to f, or skipped as garbage (0 if the ring was
  ///         empty).
  template <class F>
  std::size_t consume_all(F&& f, std::size_t max_items = kAllPending);

  /// Hands the oldest pending item to `f` (same signatures as consume_all) and releases it.
  /// @concurrent consumer only.
  /// @return false if the ring was empty; true if an item was released (f is not called for a
  ///         garbage slot).
  template <class F>
  [[nodiscard]] bool try_pop(F&& f);

  // ---- any side ---------------------------------------------------------------------------

  /// Items waiting, read from the shared indices.
  /// @concurrent any thread; approximate while the ring moves.
  [[nodiscard]] std::size_t size_approx() const noexcept;

  /// Counters and stamps.
  /// @concurrent any thread; see RingStatus for consistency.
  [[nodiscard]] RingStatus status() const noexcept;

  /// True once the owner has unlinked or replaced the segment: an attached producer/consumer
  /// should drop this handle and attach again.
  /// @concurrent any thread.
  [[nodiscard]] bool retired() const noexcept;

  /// Whether the segment's owner process still runs (a /proc lookup, not for the hot path).
  /// @concurrent any thread.
  [[nodiscard]] bool owner_alive() const;

  /// Slots this consumer skipped as garbage (size above slot_bytes, or not written for the item
  /// it expected), counted in this handle: the segment's own counter (RingStatus) can be
  /// overwritten by whoever else writes the segment, this one cannot.
  /// @concurrent consumer only.
  [[nodiscard]] std::uint64_t corrupt_slots_seen() const noexcept { return consumer_.corrupt; }
  /// Times this consumer found the shared indices impossible and resynchronised (head behind its
  /// tail or more than capacity ahead: everything pending is skipped; a tail that is not its
  /// own: rewritten), counted in this handle.
  /// @concurrent consumer only.
  [[nodiscard]] std::uint64_t index_resyncs_seen() const noexcept { return consumer_.resyncs; }

  /// @concurrent any thread (immutable after create/attach).
  [[nodiscard]] const std::string& name() const noexcept { return name_; }
  /// @concurrent any thread (immutable after create/attach).
  [[nodiscard]] std::size_t slot_bytes() const noexcept { return slot_bytes_; }
  /// @concurrent any thread (immutable after create/attach).
  [[nodiscard]] std::size_t capacity() const noexcept { return capacity_; }
  /// @concurrent any thread (immutable after create/attach).
  [[nodiscard]] Role role() const noexcept { return role_; }
  /// True for the handle create() returned.
  /// @concurrent any thread (immutable after create/attach).
  [[nodiscard]] bool is_owner() const noexcept { return owner_; }
  /// create(): whether a stale segment of the same name was replaced.
  /// @concurrent any thread (immutable after create/attach).
  [[nodiscard]] bool replaced_stale() const noexcept { return !stale_reason_.empty(); }
  /// create(): why the replaced segment was judged stale, e.g. "owner pid 4242 is dead"; empty
  /// if nothing was replaced.
  /// @concurrent any thread (immutable after create/attach).
  [[nodiscard]] const std::string& stale_reason() const noexcept { return stale_reason_; }
  /// create(): the new segment's mode and group, and why the asked-for group was not given
  /// (e.g. "mode 0640, group 'safetrack' (gid 990)" or "mode 0640, group gid 1000 of the
  /// creator: no group 'safetrack'"), for the log.
  /// @concurrent any thread (immutable after create/attach).
  [[nodiscard]] const std::string& access_note() const noexcept { return access_note_; }
  /// Whether lock_memory was asked for and mlock succeeded.
  /// @concurrent any thread (immutable after create/attach).
  [[nodiscard]] bool memory_locked() const noexcept { return memory_locked_; }

 private:
  ShmRing() = default;
  void reset() noexcept;
  void steal(ShmRing& other) noexcept;
  /// Takes a mapped, validated segment (mapped whole at `header`) as this handle's.
  void adopt(detail::SegmentHeader* header, std::size_t slot_bytes, std::size_t capacity, Role role,
             std::size_t mapped_bytes, pid_t pid, std::uint64_t claim) noexcept;
  [[nodiscard]] std::byte* slot_at(std::uint64_t sequence) const noexcept {
    return slots_ + (sequence & mask_) * stride_;
  }
  [[nodiscard]] std::byte* claim_slot() noexcept;
  void publish(std::byte* slot, std::size_t bytes, MonoTimeNs stamp) noexcept;
  /// FUTEX_WAKE on the doorbell (out of line: only when the consumer announced a wait).
  void wake_consumer() noexcept;
  /// Whether items are committed that this consumer has not released (reads the shared head).
  [[nodiscard]] bool pending_for_consumer() const noexcept;
  /// Untrusted-index handling, out of line (never on a sound ring's path).
  void resync_producer() noexcept;
  void resync_consumer(std::uint64_t head) noexcept;
  void repair_tail() noexcept;
  void count_corrupt_slot() noexcept;
  friend class RingWaitSet;
  static void bump(std::atomic<std::uint64_t>& counter) noexcept;

  // ---- immutable after create/attach: read by both sides, written by neither ----
  detail::SegmentHeader* header_{nullptr};
  std::byte* slots_{nullptr};
  std::uint64_t mask_{0};
  std::uint64_t stride_{0};
  std::size_t slot_bytes_{0};
  std::size_t capacity_{0};
  bool can_produce_{false};
  bool can_consume_{false};
  Role role_{Role::kConsumer};

  // ---- cold: lifetime bookkeeping ----
  bool owner_{false};
  bool unlink_on_destroy_{false};
  bool memory_locked_{false};
  std::size_t mapped_bytes_{0};
  pid_t handle_pid_{0};     ///< process that made this handle (fork children do not clean up)
  std::uint64_t claim_{0};  ///< our claim word in producer_claim / consumer_claim
  dev_t device_{0};         ///< identity of our segment file, to unlink only our own
  ino_t inode_{0};
  std::string name_;
  std::string stale_reason_;
  std::string access_note_;

  // ---- producer-private, on its own line pair: the producer's index and its cached copy of the
  // consumer index (refreshed only when the cache says full) ----
  struct alignas(detail::kGroupAlignBytes) ProducerSide {
    std::uint64_t head{0};
    std::uint64_t tail_cache{0};
    bool claimed{false};
  } producer_;

  // ---- consumer-private, on its own line pair: the consumer's index and its cached copy of the
  // producer index (refreshed only when the cache says empty or too few) ----
  struct alignas(detail::kGroupAlignBytes) ConsumerSide {
    std::uint64_t tail{0};
    std::uint64_t head_cache{0};
    std::uint64_t corrupt{0};  ///< private count of skipped garbage slots
    std::uint64_t resyncs{0};  ///< private count of index resynchronisations
  } consumer_;
};

/// How RingWaitSet::wait_until ended.
enum class WaitResult : std::uint8_t {
  kReady,     ///< a ring of the set has committed items this consumer has not released
  kTimedOut,  ///< the deadline passed and nothing is pending
};

/// Options of RingWaitSet.
struct WaitSetOptions {
  /// Without futex_waitv (Linux < 5.16, or a seccomp filter that refuses it): the wait polls
  /// the rings every this many ns (bounded sleeps), so a commit is seen at most this late.
  MonoTimeNs fallback_poll_ns{1'000'000};
  /// Tests: use the polling fallback even where futex_waitv works.
  bool force_fallback{false};
};

/// The consumer side of the rings' doorbells: sleeps until a batch is committed to ANY of its
/// rings (across processes: each ring's doorbell is a shared futex word in its segment), or an
/// absolute CLOCK_MONOTONIC deadline. Waiting is the consumer's business only: the rings stay
/// lock-free, a producer never waits, and it makes a system call (FUTEX_WAKE) only while the
/// consumer announced that it may sleep.
///
/// Lost-wakeup ordering, per wait: announce (consumer_waiting = 1, seq_cst) on every ring; read
/// every ring's bell (seq_cst); re-check every ring for pending items; only then futex_waitv on
/// all bells with the values read. A commit after the bell read changes the word (the kernel
/// returns at once) and sees the announcement (it wakes); one before it is seen as pending.
///
///   RingWaitSet waits;                      // configure time: may allocate
///   waits.add(lidar_ring); waits.add(depth_ring);
///   while (running) {
///     waits.wait_until(next_deadline_ns);    // hot path: no allocation
///     lidar_ring.consume_all(...); depth_ring.consume_all(...);
///   }
/// @concurrent one thread, the consumer of every ring added (add() and wait_until() alike).
class RingWaitSet {
 public:
  /// futex_waitv waits on at most this many words (FUTEX_WAITV_MAX).
  static constexpr std::size_t kMaxRings = 128;

  /// Probes futex_waitv once (a call the kernel refuses with EINVAL when it has the syscall).
  explicit RingWaitSet(const WaitSetOptions& options = {});
  RingWaitSet(RingWaitSet&&) noexcept = default;
  RingWaitSet& operator=(RingWaitSet&&) noexcept = default;
  RingWaitSet(const RingWaitSet&) = delete;
  RingWaitSet& operator=(const RingWaitSet&) = delete;
  /// Withdraws any announcement left (none is, after wait_until returned).
  ~RingWaitSet() = default;

  /// Adds `ring` (a consumer-role handle that outlives this set and is not moved meanwhile).
  /// Allocates: call before the hot loop.
  /// @return false if the ring cannot consume or the set already holds kMaxRings.
  bool add(ShmRing& ring);

  /// Returns kReady as soon as a ring of the set has pending items (at once if one already has),
  /// or kTimedOut at `deadline_ns` (CLOCK_MONOTONIC). Spurious wake-ups (a signal, a late
  /// FUTEX_WAKE of an item already consumed) are absorbed: it waits again until one of the two.
  /// kTimedOut means the sleep reached the deadline: an item committed in that same instant may
  /// be pending, so the caller consumes in both cases.
  /// No allocation; system calls only futex_waitv (or clock_nanosleep in the fallback).
  WaitResult wait_until(MonoTimeNs deadline_ns) noexcept;

  /// True when futex_waitv is used; false: polling every fallback_poll_ns.
  [[nodiscard]] bool uses_futex() const noexcept { return futex_; }
  /// One line for the log: "futex_waitv on 3 ring(s)" or why it polls instead.
  [[nodiscard]] std::string describe() const;
  /// Number of rings added.
  [[nodiscard]] std::size_t size() const noexcept { return rings_.size(); }
  /// futex_waitv calls (or fallback sleeps) made since construction.
  [[nodiscard]] std::uint64_t sleeps() const noexcept { return sleeps_; }

 private:
  /// Layout of the kernel's struct futex_waitv (checked against <linux/futex.h> in the .cpp).
  struct Waiter {
    std::uint64_t val;
    std::uint64_t uaddr;
    std::uint32_t flags;
    std::uint32_t reserved;
  };
  [[nodiscard]] bool any_pending() const noexcept;
  void announce(std::uint32_t value) noexcept;

  std::vector<ShmRing*> rings_;
  std::vector<Waiter> waiters_;
  WaitSetOptions options_;
  bool futex_{false};
  int probe_errno_{0};  ///< why futex_waitv is not used (0: it is, or forced off)
  std::uint64_t sleeps_{0};
};

/// Read-only window on a ring for monitoring processes: maps the segment header O_RDONLY with
/// PROT_READ and never writes a byte, so it cannot disturb the producer or the consumer (it holds
/// no role claim either). Move-only; unmaps on destruction.
class RingStatusView {
 public:
  /// Maps `name` read-only after checking name, magic, version, header consistency and size.
  /// @concurrent any thread, any time.
  /// @return the same errors as ShmRing::attach, minus the expectation and role ones.
  static Expected<RingStatusView, RingError> attach_readonly(std::string_view name);

  RingStatusView(RingStatusView&& other) noexcept;
  RingStatusView& operator=(RingStatusView&& other) noexcept;
  RingStatusView(const RingStatusView&) = delete;
  RingStatusView& operator=(const RingStatusView&) = delete;
  /// @concurrent not concurrent with any other method of this view.
  ~RingStatusView();

  /// @concurrent any thread; see RingStatus for consistency.
  [[nodiscard]] RingStatus status() const noexcept;
  /// Whether the segment's owner process still runs (a /proc lookup).
  /// @concurrent any thread.
  [[nodiscard]] bool owner_alive() const;
  /// @concurrent any thread (immutable).
  [[nodiscard]] const std::string& name() const noexcept { return name_; }

 private:
  RingStatusView() = default;
  const detail::SegmentHeader* header_{nullptr};
  std::size_t mapped_bytes_{0};
  std::string name_;
};

}  // namespace safetrack::ipc

#include "safetrack/ipc/detail/shm_ring.inl"
