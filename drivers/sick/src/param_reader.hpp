#pragma once
// Reads the parameters of one telegram in either encoding (internal to the SICK codec).
#include <bit>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

#include "safetrack/core/expected.hpp"
#include "safetrack/drivers/sick/cola.hpp"

namespace safetrack::drivers::sick::detail {

inline std::string_view as_text(std::span<const std::byte> b) {
  return {reinterpret_cast<const char*>(b.data()), b.size()};
}

class ParamReader {
 public:
  ParamReader(std::span<const std::byte> params, Encoding enc) : p_(params), enc_(enc) {}

  std::size_t remaining() const { return p_.size() - pos_; }
  bool at_end() const {
    if (enc_ == Encoding::kColaB) return pos_ >= p_.size();
    std::size_t i = pos_;
    while (i < p_.size() && p_[i] == std::byte{' '}) ++i;
    return i >= p_.size();
  }
  std::size_t position() const { return pos_; }

  /// An unsigned field of `bytes` bytes (1, 2, 4).
  Expected<std::uint32_t, ParseError> u(int bytes) {
    if (enc_ == Encoding::kColaB) {
      if (remaining() < static_cast<std::size_t>(bytes)) return Unexpected{ParseError::kTruncated};
      std::uint32_t v = 0;
      for (int i = 0; i < bytes; ++i) v = (v << 8) | std::to_integer<std::uint32_t>(p_[pos_++]);
      return v;
    }
    auto t = token();
    if (!t) return Unexpected{t.error()};
    auto v = number(*t, bytes, false);
    if (!v) return Unexpected{v.error()};
    return static_cast<std::uint32_t>(*v);
  }

  /// A signed field of `bytes` bytes (CoLa-A: hex is the two's complement, +/- decimal).
  Expected<std::int32_t, ParseError> i(int bytes) {
    if (enc_ == Encoding::kColaB) {
      auto v = u(bytes);
      if (!v) return Unexpected{v.error()};
      const int shift = 32 - 8 * bytes;
      return static_cast<std::int32_t>(*v << shift) >> shift;
    }
    auto t = token();
    if (!t) return Unexpected{t.error()};
    auto v = number(*t, bytes, true);
    if (!v) return Unexpected{v.error()};
    return static_cast<std::int32_t>(*v);
  }

  Expected<float, ParseError> f32() {
    if (enc_ == Encoding::kColaA) {
      auto t = token();
      if (!t) return Unexpected{t.error()};
      if (!t->empty() && ((*t)[0] == '+' || (*t)[0] == '-')) {
        auto v = number(*t, 4, true);  // a decimal integer written as a float
        if (!v) return Unexpected{v.error()};
        return static_cast<float>(*v);
      }
      auto v = number(*t, 4, false);
      if (!v) return Unexpected{v.error()};
      return std::bit_cast<float>(static_cast<std::uint32_t>(*v));
    }
    auto v = u(4);
    if (!v) return Unexpected{v.error()};
    return std::bit_cast<float>(*v);
  }

  /// Exactly n characters: CoLa-B n raw bytes, CoLa-A one token of n characters.
  Expected<std::string_view, ParseError> chars(std::size_t n) {
    if (enc_ == Encoding::kColaB) {
      if (remaining() < n) return Unexpected{ParseError::kTruncated};
      const auto s = as_text(p_.subspan(pos_, n));
      pos_ += n;
      return s;
    }
    auto t = token();
    if (!t) return Unexpected{t.error()};
    if (t->size() != n) return Unexpected{ParseError::kBadToken};
    return *t;
  }

  /// A length-prefixed string: CoLa-B u8 length + chars; CoLa-A "<len> <chars>" where the chars
  /// may contain spaces (they are taken by count, not by token).
  Expected<std::string_view, ParseError> string() {
    auto len = u(1);
    if (!len) return Unexpected{len.error()};
    if (enc_ == Encoding::kColaA) {
      if (*len == 0) return std::string_view{};
      if (pos_ >= p_.size() || p_[pos_] != std::byte{' '})
        return Unexpected{ParseError::kTruncated};
      ++pos_;
    }
    if (remaining() < *len) return Unexpected{ParseError::kTruncated};
    const auto s = as_text(p_.subspan(pos_, *len));
    pos_ += *len;
    return s;
  }

  /// `count` values of `bytes` bytes each, validated; returns their raw bytes (CoLa-B: count *
  /// bytes big-endian bytes; CoLa-A: the text of the count tokens, single-space separated).
  Expected<std::span<const std::byte>, ParseError> array(std::size_t count, int bytes) {
    if (enc_ == Encoding::kColaB) {
      const std::size_t n = count * static_cast<std::size_t>(bytes);
      if (remaining() < n) return Unexpected{ParseError::kTruncated};
      const auto s = p_.subspan(pos_, n);
      pos_ += n;
      return s;
    }
    skip_spaces();
    const std::size_t begin = pos_;
    std::size_t end = pos_;
    for (std::size_t k = 0; k < count; ++k) {
      auto t = token();
      if (!t) return Unexpected{t.error()};
      auto v = number(*t, bytes, false);
      if (!v) return Unexpected{v.error()};
      end = pos_;
    }
    return p_.subspan(begin, end - begin);
  }

  /// One CoLa-A token (after skipping the separating spaces).
  Expected<std::string_view, ParseError> token() {
    skip_spaces();
    const std::size_t begin = pos_;
    while (pos_ < p_.size() && p_[pos_] != std::byte{' '}) ++pos_;
    if (pos_ == begin) return Unexpected{ParseError::kTruncated};
    return as_text(p_.subspan(begin, pos_ - begin));
  }

  /// A CoLa-A number token: hex (two's complement when `is_signed`), or +/- decimal.
  static Expected<std::int64_t, ParseError> number(std::string_view t, int bytes, bool is_signed) {
    if (t.empty()) return Unexpected{ParseError::kBadToken};
    const int bits = 8 * bytes;
    if (t[0] == '+' || t[0] == '-') {
      const bool neg = t[0] == '-';
      if (t.size() < 2 || t.size() > 12) return Unexpected{ParseError::kBadToken};
      std::int64_t v = 0;
      for (std::size_t k = 1; k < t.size(); ++k) {
        if (t[k] < '0' || t[k] > '9') return Unexpected{ParseError::kBadToken};
        v = v * 10 + (t[k] - '0');
      }
      if (neg) v = -v;
      const std::int64_t lo = is_signed ? -(std::int64_t{1} << (bits - 1)) : (neg ? 0 : 0);
      const std::int64_t hi =
          is_signed ? (std::int64_t{1} << (bits - 1)) - 1 : (std::int64_t{1} << bits) - 1;
      if (v < lo || v > hi) return Unexpected{ParseError::kValueOutOfRange};
      return v;
    }
    if (t.size() > static_cast<std::size_t>(2 * bytes)) {
      // Leading zeros beyond the width are harmless; anything else overflows.
      std::size_t z = 0;
      while (z + 2 * bytes < t.size() && t[z] == '0') ++z;
      if (z + 2 * bytes < t.size()) return Unexpected{ParseError::kValueOutOfRange};
      t.remove_prefix(z);
    }
    std::uint64_t v = 0;
    for (const char c : t) {
      int d;
      if (c >= '0' && c <= '9')
        d = c - '0';
      else if (c >= 'A' && c <= 'F')
        d = c - 'A' + 10;
      else if (c >= 'a' && c <= 'f')
        d = c - 'a' + 10;
      else
        return Unexpected{ParseError::kBadToken};
      v = (v << 4) | static_cast<std::uint64_t>(d);
    }
    if (is_signed && bits < 64 && (v >> (bits - 1)) != 0) {
      return static_cast<std::int64_t>(v) - (std::int64_t{1} << bits);
    }
    return static_cast<std::int64_t>(v);
  }

 private:
  void skip_spaces() {
    while (pos_ < p_.size() && p_[pos_] == std::byte{' '}) ++pos_;
  }

  std::span<const std::byte> p_;
  Encoding enc_;
  std::size_t pos_{0};
};

}  // namespace safetrack::drivers::sick::detail

// Unwraps an Expected into `var` or returns its error from the enclosing function.
#define SICK_TRY(var, expr)                                   \
  auto var##_result = (expr);                                 \
  if (!var##_result) return Unexpected{var##_result.error()}; \
  auto var = *var##_result  // NOLINT
