#pragma once
// Helpers shared by the SICK tests: the real TiM capture and byte-string literals.
#include <cstddef>
#include <cstdint>
#include <fstream>
#include <iterator>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace safetrack::sick_test {

inline std::vector<std::byte> read_file(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  const std::vector<char> chars((std::istreambuf_iterator<char>(f)),
                                std::istreambuf_iterator<char>());
  std::vector<std::byte> out(chars.size());
  for (std::size_t i = 0; i < chars.size(); ++i) out[i] = static_cast<std::byte>(chars[i]);
  return out;
}

/// The real TiM stream (16 CoLa-B telegrams of 3374 bytes, device -> host).
inline std::vector<std::byte> tim_capture() {
  return read_file(std::string(SAFETRACK_SICK_TEST_DATA_DIR) +
                   "/tim-colab-16-scans.device-to-host.bin");
}
inline constexpr std::size_t kTimFrameBytes = 3374;
inline constexpr std::size_t kTimFrames = 16;

/// "02020202 00000017 ..." -> bytes (spaces ignored).
inline std::vector<std::byte> hex_bytes(std::string_view hex) {
  std::vector<std::byte> out;
  int hi = -1;
  for (const char c : hex) {
    int v;
    if (c >= '0' && c <= '9')
      v = c - '0';
    else if (c >= 'a' && c <= 'f')
      v = c - 'a' + 10;
    else if (c >= 'A' && c <= 'F')
      v = c - 'A' + 10;
    else
      continue;
    if (hi < 0) {
      hi = v;
    } else {
      out.push_back(static_cast<std::byte>(hi * 16 + v));
      hi = -1;
    }
  }
  return out;
}

inline std::vector<std::byte> text_bytes(std::string_view s) {
  std::vector<std::byte> out(s.size());
  for (std::size_t i = 0; i < s.size(); ++i) out[i] = static_cast<std::byte>(s[i]);
  return out;
}

inline std::string as_string(std::span<const std::byte> b) {
  return {reinterpret_cast<const char*>(b.data()), b.size()};
}

}  // namespace safetrack::sick_test
