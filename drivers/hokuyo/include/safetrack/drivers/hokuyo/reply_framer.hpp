#pragma once
// Reassembles SCIP replies from a byte stream that TCP cuts anywhere. A reply ends with an empty
// line (LF LF; CR before an LF is tolerated). The framer owns one fixed buffer: no allocation
// after construction, and a reply is handed out as a view into that buffer.
//
//   buffer_  [ consumed | begin_ ... scan_ ........ end_ | free (write_area) ]
//                         ^ start of the next reply        ^ bytes received so far
//
// Resynchronisation: replies are cut only at empty lines, so garbage costs at most the reply it
// is glued to (the parser rejects that one) and stray empty lines are skipped. A "reply" that
// does not end within the buffer's capacity is dropped up to its next empty line (`overflows`).
#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>

namespace safetrack::drivers::hokuyo {

class ReplyFramer {
 public:
  /// Largest reply kept: an ME scan of 1081 steps is about 6.8 kB.
  static constexpr std::size_t kCapacity = 16384;

  struct Counters {
    std::uint64_t replies{0};          ///< complete replies handed out
    std::uint64_t overflows{0};        ///< replies longer than kCapacity, dropped
    std::uint64_t bytes_discarded{0};  ///< bytes of dropped replies
  };

  ReplyFramer() = default;
  ReplyFramer(const ReplyFramer&) = delete;
  ReplyFramer& operator=(const ReplyFramer&) = delete;

  /// Free space to receive into (e.g. with recv()); then commit() what was written. Empty only
  /// while a complete reply waits to be taken with next(). Invalidates views from next().
  std::span<std::byte> write_area();
  /// Marks `n` bytes of write_area() as received.
  void commit(std::size_t n);
  /// Copies as much of `bytes` as fits; returns the number copied. Invalidates views.
  std::size_t feed(std::span<const std::byte> bytes);

  /// The next complete reply: its bytes from the echo up to and including the terminating
  /// empty line. The view is valid until the next write_area(), commit(), feed() or reset().
  std::optional<std::span<const std::byte>> next();

  /// Drops everything buffered (after a reconnect).
  void reset();

  /// Bytes received but not yet handed out as a reply.
  std::size_t buffered() const { return end_ - begin_; }
  const Counters& counters() const { return counters_; }

 private:
  /// Scans from scan_ for the end of the reply starting at begin_; returns its end offset
  /// (remembered in pending_end_ until next() takes the reply).
  std::optional<std::size_t> find_reply_end();
  void compact();

  std::array<std::byte, kCapacity> buffer_{};
  std::size_t begin_{0};
  std::size_t scan_{0};
  std::size_t end_{0};
  std::optional<std::size_t> pending_end_;  ///< end of a complete reply found, not yet taken
  bool line_has_content_{false};            ///< the line being scanned has a byte other than CR
  bool reply_has_content_{false};           ///< the reply being scanned has a non-empty line
  bool discarding_{false};                  ///< dropping the rest of an overflowed reply
  Counters counters_;
};

}  // namespace safetrack::drivers::hokuyo
