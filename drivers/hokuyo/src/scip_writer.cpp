#include "safetrack/drivers/hokuyo/scip_writer.hpp"

#include <array>

namespace safetrack::drivers::hokuyo {

void ReplyWriter::put(char c) {
  if (size_ >= out_.size()) {
    ok_ = false;
    return;
  }
  out_[size_++] = c;
}

void ReplyWriter::put(std::string_view s) {
  for (const char c : s) put(c);
}

ReplyWriter& ReplyWriter::echo(std::string_view text) {
  put(text);
  put('\n');
  return *this;
}

ReplyWriter& ReplyWriter::status(std::string_view code) {
  put(code);
  put(checksum(code));
  put('\n');
  return *this;
}

ReplyWriter& ReplyWriter::key_value(std::string_view key, std::string_view value) {
  const std::size_t start = size_;
  put(key);
  put(':');
  put(value);
  const char sum = ok_ ? checksum({out_.data() + start, size_ - start}) : '0';
  put(';');
  put(sum);
  put('\n');
  return *this;
}

ReplyWriter& ReplyWriter::timestamp(std::uint32_t ms) {
  std::array<char, 4> t{};
  encode(ms % kTimestampModulus, t);
  put({t.data(), t.size()});
  put(checksum({t.data(), t.size()}));
  put('\n');
  return *this;
}

ReplyWriter& ReplyWriter::data(std::span<const std::uint32_t> ranges,
                               std::span<const std::uint32_t> intensities, std::size_t chars) {
  if (chars < 1 || chars > 4 || (!intensities.empty() && intensities.size() != ranges.size())) {
    ok_ = false;
    return *this;
  }
  const std::uint32_t max_value = (1U << (6U * chars)) - 1U;
  std::size_t in_line = 0;
  unsigned sum = 0;
  const auto put_value = [&](std::uint32_t v) {
    std::array<char, 4> enc{};
    encode(v > max_value ? max_value : v, std::span<char>(enc.data(), chars));
    for (std::size_t i = 0; i < chars; ++i) {
      put(enc[i]);
      sum += static_cast<unsigned char>(enc[i]);
      if (++in_line == kMaxDataChars) {
        put(static_cast<char>((sum & 0x3FU) + 0x30U));
        put('\n');
        in_line = 0;
        sum = 0;
      }
    }
  };
  for (std::size_t i = 0; i < ranges.size(); ++i) {
    put_value(ranges[i]);
    if (!intensities.empty()) put_value(intensities[i]);
  }
  if (in_line > 0) {
    put(static_cast<char>((sum & 0x3FU) + 0x30U));
    put('\n');
  }
  return *this;
}

ReplyWriter& ReplyWriter::end() {
  put('\n');
  return *this;
}

}  // namespace safetrack::drivers::hokuyo
