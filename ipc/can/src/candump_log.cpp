#include "safetrack/ipc/can/candump_log.hpp"

#include <cstdio>
#include <limits>

namespace safetrack::ipc::can {
namespace {

constexpr std::uint32_t kErrFlag = 0x20000000U;  // CAN_ERR_FLAG of <linux/can.h>
constexpr std::uint32_t kEffMask = 0x1FFFFFFFU;
constexpr std::int64_t kNsPerSecond = 1'000'000'000;

std::string_view trim(std::string_view s) {
  while (!s.empty() &&
         (s.front() == ' ' || s.front() == '\t' || s.front() == '\r' || s.front() == '\n')) {
    s.remove_prefix(1);
  }
  while (!s.empty() &&
         (s.back() == ' ' || s.back() == '\t' || s.back() == '\r' || s.back() == '\n')) {
    s.remove_suffix(1);
  }
  return s;
}

int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

bool parse_hex_u32(std::string_view s, std::uint32_t& out) {
  if (s.empty() || s.size() > 8) return false;
  std::uint32_t v = 0;
  for (char c : s) {
    const int h = hex_value(c);
    if (h < 0) return false;
    v = (v << 4) | static_cast<std::uint32_t>(h);
  }
  out = v;
  return true;
}

bool parse_decimal(std::string_view s, std::int64_t& out) {
  if (s.empty() || s.size() > 18) return false;
  std::int64_t v = 0;
  for (char c : s) {
    if (c < '0' || c > '9') return false;
    v = v * 10 + (c - '0');
  }
  out = v;
  return true;
}

Unexpected<std::string> fail(std::string what, std::string_view line) {
  return Unexpected{what + " in candump line '" + std::string(line) + "'"};
}

}  // namespace

bool is_candump_comment(std::string_view line) noexcept {
  const std::string_view t = trim(line);
  return t.empty() || t.front() == '#';
}

Expected<CandumpRecord, std::string> parse_candump_line(std::string_view raw) {
  const std::string_view line = trim(raw);
  CandumpRecord rec;
  // "(seconds.fraction)"
  if (line.empty() || line.front() != '(') return fail("missing '(timestamp)'", line);
  const auto close = line.find(')');
  if (close == std::string_view::npos) return fail("unterminated timestamp", line);
  const std::string_view stamp = line.substr(1, close - 1);
  const auto dot = stamp.find('.');
  std::int64_t seconds = 0;
  std::int64_t fraction = 0;
  const std::string_view frac_text =
      dot == std::string_view::npos ? std::string_view{} : stamp.substr(dot + 1);
  if (!parse_decimal(stamp.substr(0, dot), seconds) ||
      (dot != std::string_view::npos &&
       (frac_text.size() > 9 || !parse_decimal(frac_text, fraction)))) {
    return fail("bad timestamp", line);
  }
  for (std::size_t i = frac_text.size(); i < 9; ++i) fraction *= 10;
  // Up to 18 digits of seconds parse, but only about 9.2e9 s fit in int64 nanoseconds: a larger
  // stamp would wrap to a negative time. No clock candump reads gets there, so it is refused.
  if (seconds > (std::numeric_limits<std::int64_t>::max() - fraction) / kNsPerSecond) {
    return fail("timestamp out of range", line);
  }
  rec.stamp_ns = seconds * kNsPerSecond + fraction;

  // " iface "
  std::string_view rest = trim(line.substr(close + 1));
  const auto space = rest.find_first_of(" \t");
  if (space == std::string_view::npos) return fail("missing interface or frame", line);
  rec.interface = std::string(rest.substr(0, space));
  rest = trim(rest.substr(space + 1));

  // "id#data", "id#R", "id##Fdata"
  const auto hash = rest.find('#');
  if (hash == std::string_view::npos) return fail("missing '#'", line);
  const std::string_view id_text = rest.substr(0, hash);
  std::uint32_t id = 0;
  if ((id_text.size() != 3 && id_text.size() != 8) || !parse_hex_u32(id_text, id)) {
    return fail("bad CAN id (3 or 8 hex digits)", line);
  }
  rec.extended = id_text.size() == 8;
  if (rec.extended) {
    rec.error_frame = (id & kErrFlag) != 0;
    rec.can_id = id & kEffMask;
  } else {
    if (id > 0x7FF) return fail("standard CAN id above 0x7FF", line);
    rec.can_id = id;
  }
  std::string_view data = rest.substr(hash + 1);
  std::size_t max_len = 8;
  if (!data.empty() && data.front() == '#') {
    rec.fd = true;
    max_len = 64;
    if (data.size() < 2 || hex_value(data[1]) < 0) return fail("bad CAN FD flags", line);
    data.remove_prefix(2);
  } else if (!data.empty() && (data.front() == 'R' || data.front() == 'r')) {
    rec.remote = true;
    return rec;
  }
  std::size_t n = 0;
  for (std::size_t i = 0; i < data.size();) {
    if (data[i] == '.') {  // cansend allows '.' between bytes
      ++i;
      continue;
    }
    if (i + 1 >= data.size()) return fail("odd number of hex digits", line);
    const int hi = hex_value(data[i]);
    const int lo = hex_value(data[i + 1]);
    if (hi < 0 || lo < 0) return fail("bad hex data", line);
    if (n >= max_len) return fail("too many data bytes", line);
    rec.data[n++] = static_cast<std::uint8_t>((hi << 4) | lo);
    i += 2;
  }
  rec.length = static_cast<std::uint8_t>(n);
  return rec;
}

std::string format_candump_line(const CandumpRecord& r) {
  char head[64];
  const long long seconds = r.stamp_ns / 1'000'000'000;
  const long long micros = (r.stamp_ns % 1'000'000'000) / 1000;
  std::snprintf(head, sizeof head, "(%lld.%06lld) ", seconds, micros);
  std::string out = head;
  out += r.interface;
  char id[16];
  if (r.extended || r.error_frame) {
    std::snprintf(id, sizeof id, " %08X#",
                  static_cast<unsigned>(r.can_id | (r.error_frame ? kErrFlag : 0U)));
  } else {
    std::snprintf(id, sizeof id, " %03X#", static_cast<unsigned>(r.can_id));
  }
  out += id;
  if (r.remote) return out + "R";
  if (r.fd) out += "#0";
  static constexpr char kHex[] = "0123456789ABCDEF";
  for (std::size_t i = 0; i < r.length && i < r.data.size(); ++i) {
    out += kHex[r.data[i] >> 4];
    out += kHex[r.data[i] & 0xF];
  }
  return out;
}

}  // namespace safetrack::ipc::can
