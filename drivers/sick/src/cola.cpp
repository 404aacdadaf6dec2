#include "safetrack/drivers/sick/cola.hpp"

#include <algorithm>
#include <bit>
#include <cstring>

#include "param_reader.hpp"

namespace safetrack::drivers::sick {

using detail::as_text;
using detail::ParamReader;

namespace {
constexpr std::byte kStx{0x02};
constexpr std::byte kEtx{0x03};

struct TypeName {
  CommandType type;
  std::string_view text;
};
constexpr std::array<TypeName, 11> kTypes{{{CommandType::kSRN, "sRN"},
                                           {CommandType::kSRA, "sRA"},
                                           {CommandType::kSWN, "sWN"},
                                           {CommandType::kSWA, "sWA"},
                                           {CommandType::kSMN, "sMN"},
                                           {CommandType::kSAN, "sAN"},
                                           {CommandType::kSMA, "sMA"},
                                           {CommandType::kSEN, "sEN"},
                                           {CommandType::kSEA, "sEA"},
                                           {CommandType::kSSN, "sSN"},
                                           {CommandType::kSFA, "sFA"}}};

bool is_name_char(char c) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_';
}
}  // namespace

std::string_view to_string(ParseError e) {
  switch (e) {
    case ParseError::kTruncated:
      return "truncated";
    case ParseError::kBadFraming:
      return "bad framing";
    case ParseError::kBadChecksum:
      return "bad checksum";
    case ParseError::kBadCommandType:
      return "bad command type";
    case ParseError::kUnexpectedCommand:
      return "unexpected command";
    case ParseError::kBadToken:
      return "bad token";
    case ParseError::kValueOutOfRange:
      return "value out of range";
    case ParseError::kTooManyChannels:
      return "too many channels";
    case ParseError::kBadChannel:
      return "bad channel";
  }
  return "?";
}

std::string_view to_string(CommandType t) {
  for (const auto& [type, text] : kTypes) {
    if (type == t) return text;
  }
  return "?";
}

std::string_view to_string(EncodeError e) {
  switch (e) {
    case EncodeError::kBufferTooSmall:
      return "buffer too small";
    case EncodeError::kBadValue:
      return "bad value";
  }
  return "?";
}

std::uint8_t xor_checksum(std::span<const std::byte> bytes) {
  std::byte x{0};
  for (const std::byte b : bytes) x ^= b;
  return std::to_integer<std::uint8_t>(x);
}

Expected<Telegram, ParseError> split_telegram(std::span<const std::byte> payload, Encoding enc) {
  if (payload.size() < 3) return Unexpected{ParseError::kTruncated};
  const std::string_view head = as_text(payload.first(3));
  Telegram t;
  t.encoding = enc;
  bool known = false;
  for (const auto& [type, text] : kTypes) {
    if (head == text) {
      t.type = type;
      known = true;
    }
  }
  if (!known) return Unexpected{ParseError::kBadCommandType};
  std::size_t pos = 3;
  if (t.type == CommandType::kSFA) {
    if (pos < payload.size() && payload[pos] == std::byte{' '}) ++pos;
    t.params = payload.subspan(pos);
    return t;
  }
  if (pos >= payload.size() || payload[pos] != std::byte{' '}) {
    return Unexpected{ParseError::kBadFraming};
  }
  ++pos;
  const std::size_t name_begin = pos;
  while (pos < payload.size() && is_name_char(static_cast<char>(payload[pos]))) ++pos;
  if (pos == name_begin) return Unexpected{ParseError::kBadFraming};
  t.name = as_text(payload.subspan(name_begin, pos - name_begin));
  if (pos < payload.size()) {
    if (payload[pos] != std::byte{' '}) return Unexpected{ParseError::kBadFraming};
    ++pos;
  }
  t.params = payload.subspan(pos);
  return t;
}

Expected<std::span<const std::byte>, ParseError> unframe(std::span<const std::byte> frame,
                                                         Encoding enc) {
  if (enc == Encoding::kColaA) {
    if (frame.size() < 2 || frame.front() != kStx || frame.back() != kEtx) {
      return Unexpected{ParseError::kBadFraming};
    }
    const auto payload = frame.subspan(1, frame.size() - 2);
    if (std::find(payload.begin(), payload.end(), kStx) != payload.end() ||
        std::find(payload.begin(), payload.end(), kEtx) != payload.end()) {
      return Unexpected{ParseError::kBadFraming};
    }
    return payload;
  }
  if (frame.size() < kColaBOverhead) return Unexpected{ParseError::kTruncated};
  for (int i = 0; i < 4; ++i) {
    if (frame[i] != kStx) return Unexpected{ParseError::kBadFraming};
  }
  std::uint32_t len = 0;
  for (int i = 4; i < 8; ++i) len = (len << 8) | std::to_integer<std::uint32_t>(frame[i]);
  if (len != frame.size() - kColaBOverhead) return Unexpected{ParseError::kBadFraming};
  const auto payload = frame.subspan(8, len);
  if (xor_checksum(payload) != std::to_integer<std::uint8_t>(frame.back())) {
    return Unexpected{ParseError::kBadChecksum};
  }
  return payload;
}

// ------------------------------------------------------------------------------------------
// Error answers

std::string_view to_string(SopasError e) {
  switch (e) {
    case SopasError::kOk:
      return "ok";
    case SopasError::kMethodAccessDenied:
      return "method access denied (log in first)";
    case SopasError::kMethodUnknownIndex:
      return "unknown method";
    case SopasError::kVariableUnknownIndex:
      return "unknown variable";
    case SopasError::kLocalConditionFailed:
      return "local condition failed";
    case SopasError::kInvalidData:
      return "invalid data";
    case SopasError::kUnknownError:
      return "unknown error";
    case SopasError::kBufferOverflow:
      return "buffer overflow";
    case SopasError::kBufferUnderflow:
      return "buffer underflow";
    case SopasError::kUnknownType:
      return "unknown type";
    case SopasError::kVariableWriteAccessDenied:
      return "variable write access denied";
    case SopasError::kUnknownCmdForNameserver:
      return "unknown command for nameserver";
    case SopasError::kUnknownColaCommand:
      return "unknown CoLa command";
    case SopasError::kMethodServerBusy:
      return "method server busy";
    case SopasError::kFlexOutOfBounds:
      return "flex array out of bounds";
    case SopasError::kEventRegUnknownIndex:
      return "unknown event";
    case SopasError::kColaAValueOverflow:
      return "CoLa-A value overflow";
    case SopasError::kColaAInvalidCharacter:
      return "CoLa-A invalid character";
    case SopasError::kOsaiNoMessage:
      return "OSAI no message";
    case SopasError::kOsaiNoAnswerMessage:
      return "OSAI no answer message";
    case SopasError::kInternal:
      return "internal error";
    case SopasError::kHubAddressCorrupted:
      return "hub address corrupted";
    case SopasError::kHubAddressDecoding:
      return "hub address decoding";
    case SopasError::kHubAddressAddressExceeded:
      return "hub address exceeded";
    case SopasError::kHubAddressBlankExpected:
      return "hub address blank expected";
    case SopasError::kAsyncMethodsSuppressed:
      return "async methods suppressed";
    case SopasError::kComplexArraysNotSupported:
      return "complex arrays not supported";
    case SopasError::kUnknownCode:
      return "unknown error code";
  }
  return "?";
}

SopasError sopas_error_from_code(std::uint32_t code) {
  if (code <= static_cast<std::uint32_t>(SopasError::kComplexArraysNotSupported)) {
    return static_cast<SopasError>(code);
  }
  return SopasError::kUnknownCode;
}

Expected<DeviceError, ParseError> parse_error_answer(const Telegram& t) {
  if (t.type != CommandType::kSFA) return Unexpected{ParseError::kUnexpectedCommand};
  std::uint32_t code = 0;
  if (t.encoding == Encoding::kColaB) {
    // Seen as a u16 (and as a single byte): take what is there, at most four bytes.
    if (t.params.empty()) return Unexpected{ParseError::kTruncated};
    if (t.params.size() > 4) return Unexpected{ParseError::kValueOutOfRange};
    for (const std::byte b : t.params) code = (code << 8) | std::to_integer<std::uint32_t>(b);
  } else {
    ParamReader r(t.params, t.encoding);
    SICK_TRY(v, r.u(4));
    code = v;
  }
  return DeviceError{sopas_error_from_code(code), code};
}

Expected<std::uint8_t, ParseError> parse_answer_byte(const Telegram& t, CommandType type,
                                                     std::string_view name) {
  if (t.type != type || t.name != name) return Unexpected{ParseError::kUnexpectedCommand};
  ParamReader r(t.params, t.encoding);
  SICK_TRY(v, r.u(1));
  return static_cast<std::uint8_t>(v);
}

Expected<OutputRangeAnswer, ParseError> parse_output_range(const Telegram& t) {
  if (t.type != CommandType::kSRA || t.name != "LMPoutputRange") {
    return Unexpected{ParseError::kUnexpectedCommand};
  }
  ParamReader r(t.params, t.encoding);
  OutputRangeAnswer a;
  SICK_TRY(n, r.u(2));
  if (n > OutputRangeAnswer::kMaxSectors) return Unexpected{ParseError::kTooManyChannels};
  a.sector_count = static_cast<std::uint16_t>(n);
  for (std::uint32_t k = 0; k < n; ++k) {
    SICK_TRY(res, r.u(4));
    SICK_TRY(start, r.i(4));
    SICK_TRY(stop, r.i(4));
    a.sectors[k] = OutputRange{res, start, stop};
  }
  return a;
}

Expected<DeviceIdent, ParseError> parse_device_ident(const Telegram& t) {
  if (t.type != CommandType::kSRA || t.name != "DeviceIdent") {
    return Unexpected{ParseError::kUnexpectedCommand};
  }
  ParamReader r(t.params, t.encoding);
  const auto text = [&r, &t]() -> Expected<std::string_view, ParseError> {
    if (t.encoding == Encoding::kColaA) return r.string();
    SICK_TRY(len, r.u(2));
    return r.chars(len);
  };
  DeviceIdent id;
  SICK_TRY(name, text());
  SICK_TRY(version, text());
  id.name = name;
  id.version = version;
  return id;
}

// ------------------------------------------------------------------------------------------
// Encoder

TelegramWriter::TelegramWriter(std::span<std::byte> out, Encoding enc) : out_(out), enc_(enc) {
  if (enc_ == Encoding::kColaB) {
    for (int i = 0; i < 4; ++i) put(kStx);
    for (int i = 0; i < 4; ++i) put(std::byte{0});  // length, filled by finish()
  } else {
    put(kStx);
  }
}

void TelegramWriter::put(std::byte b) {
  if (pos_ < out_.size()) {
    out_[pos_] = b;
  } else {
    overflow_ = true;
  }
  ++pos_;
}

void TelegramWriter::put_text(std::string_view s) {
  for (const char c : s) put(static_cast<std::byte>(c));
}

void TelegramWriter::separator() {
  if (enc_ == Encoding::kColaA || first_param_) put(std::byte{' '});
  first_param_ = false;
}

void TelegramWriter::hex(std::uint64_t v) {
  char digits[16];
  int n = 0;
  do {
    digits[n++] = "0123456789ABCDEF"[v & 0xF];
    v >>= 4;
  } while (v != 0);
  while (n > 0) put(static_cast<std::byte>(digits[--n]));
}

TelegramWriter& TelegramWriter::command(std::string_view type_and_name) {
  put_text(type_and_name);
  return *this;
}

TelegramWriter& TelegramWriter::u8(std::uint8_t v) {
  separator();
  if (enc_ == Encoding::kColaA) {
    hex(v);
  } else {
    put(std::byte{v});
  }
  return *this;
}

TelegramWriter& TelegramWriter::u16(std::uint16_t v) {
  separator();
  if (enc_ == Encoding::kColaA) {
    hex(v);
  } else {
    put(static_cast<std::byte>(v >> 8));
    put(static_cast<std::byte>(v & 0xFF));
  }
  return *this;
}

TelegramWriter& TelegramWriter::u32(std::uint32_t v) {
  separator();
  if (enc_ == Encoding::kColaA) {
    hex(v);
  } else {
    for (int s = 24; s >= 0; s -= 8) put(static_cast<std::byte>((v >> s) & 0xFF));
  }
  return *this;
}

TelegramWriter& TelegramWriter::i32(std::int32_t v) {
  return u32(static_cast<std::uint32_t>(v));
}

TelegramWriter& TelegramWriter::f32(float v) {
  return u32(std::bit_cast<std::uint32_t>(v));
}

TelegramWriter& TelegramWriter::token(std::string_view text) {
  if (enc_ == Encoding::kColaB || text.empty() || text.find(' ') != std::string_view::npos) {
    bad_value_ = true;
    return *this;
  }
  separator();
  put_text(text);
  return *this;
}

TelegramWriter& TelegramWriter::chars(std::string_view text) {
  if (enc_ == Encoding::kColaA && (text.empty() || text.find(' ') != std::string_view::npos)) {
    bad_value_ = true;
    return *this;
  }
  separator();
  put_text(text);
  return *this;
}

TelegramWriter& TelegramWriter::string(std::string_view text) {
  if (text.size() > 255) {
    bad_value_ = true;
    return *this;
  }
  u8(static_cast<std::uint8_t>(text.size()));
  if (enc_ == Encoding::kColaA) {
    if (!text.empty()) put(std::byte{' '});
  }
  put_text(text);
  return *this;
}

TelegramWriter& TelegramWriter::raw(std::span<const std::byte> bytes) {
  for (const std::byte b : bytes) put(b);
  return *this;
}

Expected<std::size_t, EncodeError> TelegramWriter::finish() {
  if (bad_value_) return Unexpected{EncodeError::kBadValue};
  if (enc_ == Encoding::kColaA) {
    put(kEtx);
    if (overflow_) return Unexpected{EncodeError::kBufferTooSmall};
    return pos_;
  }
  if (overflow_ || pos_ + 1 > out_.size()) return Unexpected{EncodeError::kBufferTooSmall};
  const std::size_t len = pos_ - 8;
  if (len > 0xFFFFFFFFU) return Unexpected{EncodeError::kBadValue};
  for (int i = 0; i < 4; ++i) out_[4 + i] = static_cast<std::byte>((len >> (24 - 8 * i)) & 0xFF);
  put(std::byte{xor_checksum(out_.subspan(8, len))});
  return pos_;
}

Expected<std::size_t, EncodeError> encode_set_access_mode(std::span<std::byte> out, Encoding enc,
                                                          std::uint8_t level,
                                                          std::uint32_t password) {
  TelegramWriter w(out, enc);
  w.command("sMN SetAccessMode");
  if (enc == Encoding::kColaA) {
    // Devices and SICK's tools write the level with two digits: "sMN SetAccessMode 03 F4724744".
    const char digits[2] = {static_cast<char>('0' + (level / 16) % 10),
                            "0123456789ABCDEF"[level % 16]};
    w.token(std::string_view(digits, 2));
  } else {
    w.u8(level);
  }
  w.u32(password);
  return w.finish();
}

Expected<std::size_t, EncodeError> encode_read_output_range(std::span<std::byte> out,
                                                            Encoding enc) {
  TelegramWriter w(out, enc);
  w.command("sRN LMPoutputRange");
  return w.finish();
}

Expected<std::size_t, EncodeError> encode_read_device_ident(std::span<std::byte> out,
                                                            Encoding enc) {
  TelegramWriter w(out, enc);
  w.command("sRN DeviceIdent");
  return w.finish();
}

Expected<std::size_t, EncodeError> encode_start_measurement(std::span<std::byte> out,
                                                            Encoding enc) {
  TelegramWriter w(out, enc);
  w.command("sMN LMCstartmeas");
  return w.finish();
}

Expected<std::size_t, EncodeError> encode_run(std::span<std::byte> out, Encoding enc) {
  TelegramWriter w(out, enc);
  w.command("sMN Run");
  return w.finish();
}

Expected<std::size_t, EncodeError> encode_scan_subscription(std::span<std::byte> out, Encoding enc,
                                                            bool subscribe) {
  TelegramWriter w(out, enc);
  w.command("sEN LMDscandata");
  w.u8(subscribe ? 1 : 0);
  return w.finish();
}

// ------------------------------------------------------------------------------------------
// Framer

Framer::Framer(Encoding enc, std::size_t capacity)
    : enc_(enc), buffer_(std::max<std::size_t>(capacity, 64)) {}

void Framer::reset() {
  head_ = tail_ = 0;
}

std::span<std::byte> Framer::write_area() {
  if (head_ > 0) {
    const std::size_t n = tail_ - head_;
    if (n > 0) std::memmove(buffer_.data(), buffer_.data() + head_, n);
    head_ = 0;
    tail_ = n;
  }
  return std::span<std::byte>(buffer_).subspan(tail_);
}

void Framer::commit(std::size_t n) {
  tail_ = std::min(tail_ + n, buffer_.size());
}

std::size_t Framer::push(std::span<const std::byte> bytes) {
  const auto area = write_area();
  const std::size_t n = std::min(area.size(), bytes.size());
  if (n > 0) std::memcpy(area.data(), bytes.data(), n);
  commit(n);
  return n;
}

void Framer::skip_garbage(std::size_t n) {
  head_ += n;
  counters_.garbage_bytes += n;
}

std::span<const std::byte> Framer::next() {
  return enc_ == Encoding::kColaB ? next_cola_b() : next_cola_a();
}

std::span<const std::byte> Framer::next_cola_b() {
  for (;;) {
    const std::span<const std::byte> data(buffer_.data() + head_, tail_ - head_);
    // Find the magic 02 02 02 02; bytes before it are garbage. Keep a partial magic at the end.
    std::size_t i = 0;
    while (i + 4 <= data.size() && !(data[i] == kStx && data[i + 1] == kStx &&
                                     data[i + 2] == kStx && data[i + 3] == kStx)) {
      ++i;
    }
    if (i + 4 > data.size()) {
      // No full magic: everything except a trailing run of STX (a magic being received) is junk.
      std::size_t keep = 0;
      while (keep < data.size() && keep < 3 && data[data.size() - 1 - keep] == kStx) ++keep;
      skip_garbage(data.size() - keep);
      return {};
    }
    if (i > 0) {
      skip_garbage(i);
      continue;
    }
    if (data.size() < 8) return {};
    std::uint32_t len = 0;
    for (int k = 4; k < 8; ++k) len = (len << 8) | std::to_integer<std::uint32_t>(data[k]);
    if (static_cast<std::uint64_t>(len) + kColaBOverhead > buffer_.size()) {
      ++counters_.oversize;
      skip_garbage(1);  // resynchronise after the first byte of this magic
      continue;
    }
    if (data.size() < len + kColaBOverhead) {
      if (tail_ == buffer_.size() && head_ == 0) {  // cannot grow: drop it
        ++counters_.oversize;
        skip_garbage(1);
        continue;
      }
      return {};
    }
    if (len == 0) {  // nothing to return: an empty frame is junk
      skip_garbage(kColaBOverhead);
      continue;
    }
    const auto payload = data.subspan(8, len);
    if (xor_checksum(payload) != std::to_integer<std::uint8_t>(data[8 + len])) {
      ++counters_.bad_checksums;
      // If the length looks right (a new frame or the end of the data follows), skip the whole
      // frame; otherwise the length itself may be corrupt: skip the magic only and search on.
      const std::size_t end = len + kColaBOverhead;
      skip_garbage(end == data.size() || data[end] == kStx ? end : 4);
      continue;
    }
    head_ += len + kColaBOverhead;
    ++counters_.telegrams;
    return payload;
  }
}

std::span<const std::byte> Framer::next_cola_a() {
  for (;;) {
    const std::span<const std::byte> data(buffer_.data() + head_, tail_ - head_);
    const auto stx = std::find(data.begin(), data.end(), kStx);
    const auto start = static_cast<std::size_t>(stx - data.begin());
    if (start > 0) {
      skip_garbage(start);
      continue;
    }
    if (data.empty()) return {};
    // data[0] is STX: look for ETX; another STX first means the previous telegram was cut.
    std::size_t k = 1;
    while (k < data.size() && data[k] != kEtx && data[k] != kStx) ++k;
    if (k == data.size()) {
      if (data.size() == buffer_.size()) {
        ++counters_.oversize;
        skip_garbage(data.size());
        continue;
      }
      return {};
    }
    if (data[k] == kStx || k == 1) {  // cut by a new STX, or an empty telegram
      skip_garbage(data[k] == kStx ? k : 2);
      continue;
    }
    head_ += k + 1;
    ++counters_.telegrams;
    return data.subspan(1, k - 1);
  }
}

}  // namespace safetrack::drivers::sick
