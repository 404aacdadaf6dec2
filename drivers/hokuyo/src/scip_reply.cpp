#include "safetrack/drivers/hokuyo/scip_reply.hpp"

namespace safetrack::drivers::hokuyo {

namespace {

bool is_upper(char c) {
  return c >= 'A' && c <= 'Z';
}
bool is_digit(char c) {
  return c >= '0' && c <= '9';
}
bool is_printable(char c) {
  return c >= 0x20 && c <= 0x7E;
}

/// Removes one CR at the end of a line.
std::string_view strip_cr(std::string_view line) {
  if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
  return line;
}

/// Decimal digits only, at most 9 of them.
Expected<std::uint32_t, ParseError> parse_decimal(std::string_view s) {
  if (s.empty() || s.size() > 9) return Unexpected{ParseError::kBadNumber};
  std::uint32_t v = 0;
  for (const char c : s) {
    if (!is_digit(c)) return Unexpected{ParseError::kBadNumber};
    v = v * 10 + static_cast<std::uint32_t>(c - '0');
  }
  return v;
}

/// Digits of a fixed-width decimal field of an echo.
bool fixed_decimal(std::string_view s, unsigned& out) {
  unsigned v = 0;
  for (const char c : s) {
    if (!is_digit(c)) return false;
    v = v * 10 + static_cast<unsigned>(c - '0');
  }
  out = v;
  return true;
}

/// Calls f(key, value) for every KEY:value;c line of a reply's body.
template <typename F>
Expected<int, ParseError> for_each_key_value(std::string_view body, F&& f) {
  LineCursor lines(body);
  std::string_view line;
  int n = 0;
  while (lines.next(line)) {
    const Expected<KeyValue, ParseError> kv = parse_key_value_line(line);
    if (!kv) return Unexpected{kv.error()};
    f(kv->key, kv->value);
    ++n;
  }
  return n;
}

/// The header of a VV/PP/II/TM reply with the expected command and a good status.
Expected<ReplyHeader, ParseError> expect_reply(std::span<const std::byte> reply,
                                               std::string_view command) {
  Expected<ReplyHeader, ParseError> h = parse_reply_header(reply);
  if (!h) return h;
  if (h->command != command) return Unexpected{ParseError::kUnexpectedCommand};
  if (!h->status.ok()) return Unexpected{ParseError::kErrorStatus};
  return h;
}

}  // namespace

bool LineCursor::next(std::string_view& line) {
  if (rest_.empty()) return false;
  const std::size_t lf = rest_.find('\n');
  if (lf == std::string_view::npos) {
    line = strip_cr(rest_);
    rest_ = {};
  } else {
    line = strip_cr(rest_.substr(0, lf));
    rest_.remove_prefix(lf + 1);
  }
  return true;
}

Expected<ReplyHeader, ParseError> parse_reply_header(std::span<const std::byte> reply) {
  std::string_view text = as_text(reply);
  // Stray empty lines before the echo (the framer drops them already).
  while (!text.empty() && (text.front() == '\n' || text.front() == '\r')) text.remove_prefix(1);
  if (text.empty()) return Unexpected{ParseError::kEmpty};

  // Echo.
  std::size_t lf = text.find('\n');
  if (lf == std::string_view::npos) return Unexpected{ParseError::kTruncated};
  ReplyHeader h;
  h.echo = strip_cr(text.substr(0, lf));
  text.remove_prefix(lf + 1);
  if (h.echo.size() < 2 || !is_upper(h.echo[0]) || !is_upper(h.echo[1])) {
    return Unexpected{ParseError::kBadEcho};
  }
  for (const char c : h.echo) {
    if (!is_printable(c)) return Unexpected{ParseError::kBadEcho};
  }
  h.command = h.echo.substr(0, 2);
  if (const std::size_t semi = h.echo.find(';'); semi != std::string_view::npos) {
    h.tag = h.echo.substr(semi + 1);
  }

  // Status.
  lf = text.find('\n');
  if (lf == std::string_view::npos) return Unexpected{ParseError::kTruncated};
  const std::string_view status = strip_cr(text.substr(0, lf));
  text.remove_prefix(lf + 1);
  if (status.size() != 3) return Unexpected{ParseError::kBadStatusLine};
  if (checksum(status.substr(0, 2)) != status[2]) return Unexpected{ParseError::kBadChecksum};
  h.status.code = {status[0], status[1]};
  h.status.kind = classify_status(h.command, h.status.code);

  // Body up to the empty line.
  std::size_t pos = 0;
  while (true) {
    lf = text.find('\n', pos);
    if (lf == std::string_view::npos) return Unexpected{ParseError::kTruncated};
    const std::string_view line = strip_cr(text.substr(pos, lf - pos));
    if (line.empty()) break;
    pos = lf + 1;
  }
  h.body = text.substr(0, pos);
  return h;
}

Expected<KeyValue, ParseError> parse_key_value_line(std::string_view line) {
  if (line.size() < 4 || line[line.size() - 2] != ';') return Unexpected{ParseError::kBadKeyValue};
  const std::string_view content = line.substr(0, line.size() - 2);
  const std::size_t colon = content.find(':');
  if (colon == std::string_view::npos || colon == 0) return Unexpected{ParseError::kBadKeyValue};
  if (checksum(content) != line.back()) return Unexpected{ParseError::kBadChecksum};
  return KeyValue{content.substr(0, colon), content.substr(colon + 1)};
}

Expected<std::string_view, ParseError> parse_data_line(std::string_view line) {
  if (line.size() < 2) return Unexpected{ParseError::kTruncated};
  if (line.size() > kMaxDataChars + 1) return Unexpected{ParseError::kLineTooLong};
  const std::string_view payload = line.substr(0, line.size() - 1);
  if (checksum(payload) != line.back()) return Unexpected{ParseError::kBadChecksum};
  return payload;
}

Expected<VersionInfo, ParseError> parse_version_reply(std::span<const std::byte> reply) {
  const Expected<ReplyHeader, ParseError> h = expect_reply(reply, "VV");
  if (!h) return Unexpected{h.error()};
  VersionInfo v;
  const Expected<int, ParseError> n =
      for_each_key_value(h->body, [&v](std::string_view key, std::string_view value) {
        if (key == "VEND") v.vendor.assign(value);
        if (key == "PROD") v.product.assign(value);
        if (key == "FIRM") v.firmware.assign(value);
        if (key == "PROT") v.protocol.assign(value);
        if (key == "SERI") v.serial.assign(value);
      });
  if (!n) return Unexpected{n.error()};
  return v;
}

Expected<SensorParameters, ParseError> parse_parameters_reply(std::span<const std::byte> reply) {
  const Expected<ReplyHeader, ParseError> h = expect_reply(reply, "PP");
  if (!h) return Unexpected{h.error()};
  SensorParameters p;
  unsigned seen = 0;
  ParseError number_error = ParseError::kBadNumber;
  bool bad_number = false;
  const auto number = [&](std::string_view value, std::uint32_t& field, unsigned bit) {
    const Expected<std::uint32_t, ParseError> v = parse_decimal(value);
    if (!v) {
      bad_number = true;
      number_error = v.error();
      return;
    }
    field = *v;
    seen |= bit;
  };
  const Expected<int, ParseError> n =
      for_each_key_value(h->body, [&](std::string_view key, std::string_view value) {
        if (key == "MODL") p.model.assign(value);
        if (key == "DMIN") number(value, p.dmin_mm, 1U << 0U);
        if (key == "DMAX") number(value, p.dmax_mm, 1U << 1U);
        if (key == "ARES") number(value, p.ares, 1U << 2U);
        if (key == "AMIN") number(value, p.amin, 1U << 3U);
        if (key == "AMAX") number(value, p.amax, 1U << 4U);
        if (key == "AFRT") number(value, p.afrt, 1U << 5U);
        if (key == "SCAN") number(value, p.scan_rpm, 1U << 6U);
      });
  if (!n) return Unexpected{n.error()};
  if (bad_number) return Unexpected{number_error};
  if (seen != 0x7FU) return Unexpected{ParseError::kMissingKey};
  if (p.ares == 0 || p.scan_rpm == 0 || p.amin > p.afrt || p.afrt > p.amax || p.amax >= p.ares ||
      p.amax > 9999 || p.amax - p.amin >= kMaxSteps || p.dmin_mm >= p.dmax_mm) {
    return Unexpected{ParseError::kInconsistentParams};
  }
  return p;
}

Expected<SensorState, ParseError> parse_state_reply(std::span<const std::byte> reply) {
  const Expected<ReplyHeader, ParseError> h = expect_reply(reply, "II");
  if (!h) return Unexpected{h.error()};
  SensorState s;
  const Expected<int, ParseError> n =
      for_each_key_value(h->body, [&s](std::string_view key, std::string_view value) {
        if (key == "MODL") s.model.assign(value);
        if (key == "LASR") s.laser_on = value.starts_with("ON");
        if (key == "SCSP") s.motor.assign(value);
        if (key == "MESM") s.mode.assign(value);
        if (key == "STAT") s.status.assign(value);
      });
  if (!n) return Unexpected{n.error()};
  return s;
}

Expected<ScanEcho, ParseError> parse_scan_echo(std::string_view echo) {
  if (const std::size_t semi = echo.find(';'); semi != std::string_view::npos) {
    echo = echo.substr(0, semi);
  }
  if (echo.size() < 2) return Unexpected{ParseError::kBadEcho};
  ScanEcho e;
  const std::string_view code = echo.substr(0, 2);
  if (code == "MD") {
    e.request.command = ScanCommand::kMD;
  } else if (code == "MS") {
    e.request.command = ScanCommand::kMS;
  } else if (code == "ME") {
    e.request.command = ScanCommand::kME;
  } else if (code == "GD") {
    e.request.command = ScanCommand::kGD;
  } else if (code == "GS") {
    e.request.command = ScanCommand::kGS;
  } else if (code == "GE") {
    e.request.command = ScanCommand::kGE;
  } else {
    return Unexpected{ParseError::kUnexpectedCommand};
  }
  const bool continuous = is_continuous(e.request.command);
  if (echo.size() != (continuous ? 15U : 12U)) return Unexpected{ParseError::kBadEcho};
  unsigned start = 0;
  unsigned end = 0;
  unsigned cluster = 0;
  if (!fixed_decimal(echo.substr(2, 4), start) || !fixed_decimal(echo.substr(6, 4), end) ||
      !fixed_decimal(echo.substr(10, 2), cluster)) {
    return Unexpected{ParseError::kBadEcho};
  }
  e.request.start_step = static_cast<std::uint16_t>(start);
  e.request.end_step = static_cast<std::uint16_t>(end);
  e.request.cluster = static_cast<std::uint8_t>(cluster);
  if (continuous) {
    unsigned skip = 0;
    unsigned count = 0;
    if (!fixed_decimal(echo.substr(12, 1), skip) || !fixed_decimal(echo.substr(13, 2), count)) {
      return Unexpected{ParseError::kBadEcho};
    }
    e.request.skip = static_cast<std::uint8_t>(skip);
    e.request.scan_count = static_cast<std::uint8_t>(count);
  }
  return e;
}

Expected<ScanReply, ParseError> parse_scan_reply(std::span<const std::byte> reply,
                                                 std::span<std::uint32_t> ranges_mm,
                                                 std::span<std::uint32_t> intensities) {
  const Expected<ReplyHeader, ParseError> h = parse_reply_header(reply);
  if (!h) return Unexpected{h.error()};
  const Expected<ScanEcho, ParseError> echo = parse_scan_echo(h->echo);
  if (!echo) return Unexpected{echo.error()};
  ScanReply out;
  out.echo = *echo;
  out.status = h->status;
  const ScanRequest& r = out.echo.request;
  const bool continuous = is_continuous(r.command);
  const bool data_status =
      continuous ? h->status.kind == StatusKind::kDataFollows : h->status.kind == StatusKind::kOk;
  if (!data_status) return out;  // the command's answer, or an error status: no data

  LineCursor lines(h->body);
  std::string_view line;
  if (!lines.next(line)) return Unexpected{ParseError::kTruncated};
  if (line.size() != 5) return Unexpected{ParseError::kBadTimestamp};
  if (checksum(line.substr(0, 4)) != line[4]) return Unexpected{ParseError::kBadChecksum};
  const Expected<std::uint32_t, ParseError> stamp = decode(line.substr(0, 4));
  if (!stamp) return Unexpected{stamp.error()};
  out.timestamp_ms = *stamp;

  const std::size_t expected = value_count(r.start_step, r.end_step, r.cluster);
  const bool with_intensity = has_intensity(r.command);
  if (expected > ranges_mm.size() || (with_intensity && expected > intensities.size())) {
    return Unexpected{ParseError::kStorageTooSmall};
  }
  const std::size_t rc = range_chars(r.command);
  const std::size_t per_step = chars_per_step(r.command);
  const std::size_t total = expected * per_step;

  // Values straddle line boundaries (64 is no multiple of 3 or 6): decode char by char.
  std::size_t chars = 0;
  std::size_t step = 0;
  std::size_t in_step = 0;
  std::uint32_t acc = 0;
  while (lines.next(line)) {
    const Expected<std::string_view, ParseError> payload = parse_data_line(line);
    if (!payload) return Unexpected{payload.error()};
    chars += payload->size();
    if (chars > total) return Unexpected{ParseError::kCountMismatch};
    for (const char c : *payload) {
      const unsigned u = static_cast<unsigned char>(c) - 0x30U;
      if (u > 0x3FU) return Unexpected{ParseError::kBadEncoding};
      acc = (acc << 6U) | u;
      ++in_step;
      if (in_step == rc) {
        ranges_mm[step] = acc;
        acc = 0;
        if (!with_intensity) {
          in_step = 0;
          ++step;
        }
      } else if (in_step == per_step) {
        intensities[step] = acc;
        acc = 0;
        in_step = 0;
        ++step;
      }
    }
  }
  if (chars != total) return Unexpected{ParseError::kCountMismatch};
  out.has_data = true;
  out.ranges_mm = ranges_mm.first(expected);
  if (with_intensity) out.intensities = intensities.first(expected);
  return out;
}

Expected<std::uint32_t, ParseError> parse_time_reply(std::span<const std::byte> reply) {
  const Expected<ReplyHeader, ParseError> h = expect_reply(reply, "TM");
  if (!h) return Unexpected{h.error()};
  LineCursor lines(h->body);
  std::string_view line;
  if (!lines.next(line)) return Unexpected{ParseError::kTruncated};
  if (line.size() != 5) return Unexpected{ParseError::kBadTimestamp};
  if (checksum(line.substr(0, 4)) != line[4]) return Unexpected{ParseError::kBadChecksum};
  return decode(line.substr(0, 4));
}

}  // namespace safetrack::drivers::hokuyo
