#include "safetrack/drivers/hokuyo/reply_framer.hpp"

#include <algorithm>
#include <cstring>

namespace safetrack::drivers::hokuyo {

namespace {
constexpr std::byte kLf{0x0A};
constexpr std::byte kCr{0x0D};
}  // namespace

void ReplyFramer::compact() {
  if (begin_ == 0) return;
  const std::size_t n = end_ - begin_;
  if (n > 0) std::memmove(buffer_.data(), buffer_.data() + begin_, n);
  scan_ -= begin_;
  if (pending_end_) *pending_end_ -= begin_;
  end_ = n;
  begin_ = 0;
}

std::span<std::byte> ReplyFramer::write_area() {
  compact();
  if (end_ == buffer_.size()) {
    // Full. A complete reply waiting for next() is not an overflow.
    if (find_reply_end()) return {};
    compact();  // stray empty lines may have been skipped
    if (end_ == buffer_.size()) {
      // One reply longer than the buffer: drop it up to its next empty line.
      ++counters_.overflows;
      counters_.bytes_discarded += end_;
      begin_ = scan_ = end_ = 0;
      discarding_ = true;
      reply_has_content_ = true;
    }
  }
  return {buffer_.data() + end_, buffer_.size() - end_};
}

void ReplyFramer::commit(std::size_t n) {
  end_ = std::min(end_ + n, buffer_.size());
}

std::size_t ReplyFramer::feed(std::span<const std::byte> bytes) {
  const std::span<std::byte> area = write_area();
  const std::size_t n = std::min(area.size(), bytes.size());
  if (n > 0) std::memcpy(area.data(), bytes.data(), n);
  commit(n);
  return n;
}

std::optional<std::size_t> ReplyFramer::find_reply_end() {
  if (pending_end_) return pending_end_;
  while (scan_ < end_) {
    const std::byte b = buffer_[scan_++];
    if (b == kLf) {
      if (line_has_content_) {
        line_has_content_ = false;
        reply_has_content_ = true;
        continue;
      }
      if (!reply_has_content_) {
        begin_ = scan_;  // a stray empty line between replies
        continue;
      }
      reply_has_content_ = false;
      pending_end_ = scan_;
      return pending_end_;
    }
    if (b != kCr) line_has_content_ = true;
  }
  return std::nullopt;
}

std::optional<std::span<const std::byte>> ReplyFramer::next() {
  while (true) {
    const std::optional<std::size_t> end = find_reply_end();
    if (!end) return std::nullopt;
    pending_end_.reset();
    const std::span<const std::byte> reply(buffer_.data() + begin_, *end - begin_);
    begin_ = *end;
    if (discarding_) {
      discarding_ = false;
      counters_.bytes_discarded += reply.size();
      continue;
    }
    ++counters_.replies;
    return reply;
  }
}

void ReplyFramer::reset() {
  begin_ = scan_ = end_ = 0;
  pending_end_.reset();
  line_has_content_ = reply_has_content_ = discarding_ = false;
}

}  // namespace safetrack::drivers::hokuyo
