#pragma once
// Reads typed values from a fuzz input, front to back; past the end every value is 0, so any
// input is a complete (if mostly zero) description.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string_view>

namespace safetrack::fuzz {

class Reader {
 public:
  Reader(const std::uint8_t* data, std::size_t size) : data_(data), size_(size) {}
  bool done() const { return pos_ >= size_; }
  std::size_t remaining() const { return pos_ < size_ ? size_ - pos_ : 0; }

  template <typename T>
  T value() {
    T v{};
    if (remaining() >= sizeof v) {
      std::memcpy(&v, data_ + pos_, sizeof v);
      pos_ += sizeof v;
    } else {
      pos_ = size_;
    }
    return v;
  }
  std::uint8_t byte() { return value<std::uint8_t>(); }
  double real() { return value<double>(); }
  /// Up to `max` bytes as text (length from the first byte).
  std::string_view text(std::size_t max) {
    // The length byte first: as two arguments of one call, their order would be unspecified,
    // and remaining() read before byte() let the text run one byte past the end (gcc, ASan).
    const std::size_t wanted = byte() % (max + 1);
    const std::size_t n = std::min<std::size_t>(wanted, remaining());
    const std::string_view s(reinterpret_cast<const char*>(data_ + pos_), n);
    pos_ += n;
    return s;
  }

 private:
  const std::uint8_t* data_;
  std::size_t size_;
  std::size_t pos_{0};
};

}  // namespace safetrack::fuzz
