#pragma once
// Helpers of the Hokuyo tests: replies built with the device-side writer, as strings.
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "safetrack/drivers/hokuyo/scip.hpp"
#include "safetrack/drivers/hokuyo/scip_writer.hpp"

namespace safetrack::drivers::hokuyo::test {

inline std::span<const std::byte> bytes(std::string_view s) {
  return std::as_bytes(std::span<const char>(s.data(), s.size()));
}

/// The echo of a scan request, e.g. "MD0000108001000".
inline std::string echo_of(const ScanRequest& r) {
  const auto c = encode_command(r);
  std::string s(c->view());
  s.pop_back();  // LF
  return s;
}

/// A complete scan reply (status 99 for continuous, 00 for single commands).
inline std::string scan_reply(const ScanRequest& r, std::uint32_t stamp_ms,
                              std::span<const std::uint32_t> ranges,
                              std::span<const std::uint32_t> intensities = {}) {
  std::string buf(scan_reply_bytes(32, ranges.size(), 6) + 64, '\0');
  ReplyWriter w(buf);
  w.echo(echo_of(r)).status(is_continuous(r.command) ? "99" : "00").timestamp(stamp_ms);
  w.data(ranges, intensities, range_chars(r.command)).end();
  buf.resize(w.size());
  return buf;
}

/// A reply without body: echo, status, end.
inline std::string status_reply(std::string_view echo, std::string_view status) {
  std::string buf(echo.size() + 8, '\0');
  ReplyWriter w(buf);
  w.echo(echo).status(status).end();
  buf.resize(w.size());
  return buf;
}

struct PpValues {
  std::string model{"UTM-30LX-EW"};
  std::uint32_t dmin{23}, dmax{60000}, ares{1440}, amin{0}, amax{1080}, afrt{540}, scan{2400};
};

inline std::string pp_reply(const PpValues& v) {
  std::string buf(512, '\0');
  ReplyWriter w(buf);
  w.echo("PP").status("00");
  w.key_value("MODL", v.model);
  w.key_value("DMIN", std::to_string(v.dmin));
  w.key_value("DMAX", std::to_string(v.dmax));
  w.key_value("ARES", std::to_string(v.ares));
  w.key_value("AMIN", std::to_string(v.amin));
  w.key_value("AMAX", std::to_string(v.amax));
  w.key_value("AFRT", std::to_string(v.afrt));
  w.key_value("SCAN", std::to_string(v.scan));
  w.end();
  buf.resize(w.size());
  return buf;
}

/// Ranges 0..n-1 mapped into [min, max] (a deterministic pattern covering the encoding).
inline std::vector<std::uint32_t> pattern(std::size_t n, std::uint32_t min, std::uint32_t max) {
  std::vector<std::uint32_t> v(n);
  for (std::size_t i = 0; i < n; ++i) {
    v[i] = min + static_cast<std::uint32_t>((i * 2654435761ULL) % (max - min + 1));
  }
  return v;
}

}  // namespace safetrack::drivers::hokuyo::test
