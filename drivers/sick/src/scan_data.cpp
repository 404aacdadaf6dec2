#include "safetrack/drivers/sick/scan_data.hpp"

#include "param_reader.hpp"

namespace safetrack::drivers::sick {

using detail::ParamReader;

namespace {

ChannelKind kind_of(std::string_view name) {
  if (name.starts_with("DIST")) return ChannelKind::kDistance;
  if (name.starts_with("RSSI")) return ChannelKind::kRssi;
  if (name.starts_with("ANGL")) return ChannelKind::kAngle;
  return ChannelKind::kOther;
}

Expected<Channel, ParseError> read_channel(ParamReader& r, int bytes, Encoding enc) {
  Channel c;
  c.encoding = enc;
  c.bits = static_cast<std::uint8_t>(8 * bytes);
  SICK_TRY(name, r.chars(5));
  for (const char ch : name) {
    if (ch < 0x21 || ch > 0x7E) return Unexpected{ParseError::kBadChannel};
  }
  c.name = name;
  c.kind = kind_of(name);
  c.echo = (name[4] >= '1' && name[4] <= '9') ? static_cast<std::uint8_t>(name[4] - '0') : 0;
  SICK_TRY(scale, r.f32());
  SICK_TRY(offset, r.f32());
  SICK_TRY(start, r.i(4));
  SICK_TRY(step, r.u(2));
  SICK_TRY(count, r.u(2));
  c.scale = scale;
  c.offset = offset;
  c.start_angle_1e4deg = start;
  c.step_1e4deg = static_cast<std::uint16_t>(step);
  c.count = static_cast<std::uint16_t>(count);
  SICK_TRY(data, r.array(count, bytes));
  c.data = data;
  return c;
}

Expected<std::uint16_t, ParseError> read_channels(ParamReader& r, int bytes, Encoding enc,
                                                  std::array<Channel, kMaxChannels>& out) {
  SICK_TRY(n, r.u(2));
  if (n > kMaxChannels) return Unexpected{ParseError::kTooManyChannels};
  for (std::uint32_t k = 0; k < n; ++k) {
    SICK_TRY(c, read_channel(r, bytes, enc));
    out[k] = c;
  }
  return static_cast<std::uint16_t>(n);
}

/// A block flag: 0 absent, 1 present, anything else malformed.
Expected<bool, ParseError> read_flag(ParamReader& r) {
  SICK_TRY(f, r.u(2));
  if (f > 1) return Unexpected{ParseError::kValueOutOfRange};
  return f == 1;
}

}  // namespace

std::size_t Channel::decode(std::span<std::uint16_t> out) const {
  const std::size_t n = std::min<std::size_t>(count, out.size());
  if (encoding == Encoding::kColaB) {
    const std::size_t w = bits == 8 ? 1 : 2;
    if (data.size() < n * w) return 0;
    const auto* p = reinterpret_cast<const unsigned char*>(data.data());
    if (w == 2) {
      for (std::size_t i = 0; i < n; ++i) {
        out[i] = static_cast<std::uint16_t>((p[2 * i] << 8) | p[2 * i + 1]);
      }
    } else {
      for (std::size_t i = 0; i < n; ++i) out[i] = p[i];
    }
    return n;
  }
  // CoLa-A: validated by the parser; tokens of hex digits (or +decimal) separated by spaces.
  ParamReader r(data, encoding);
  for (std::size_t i = 0; i < n; ++i) {
    auto v = r.u(bits == 8 ? 1 : 2);
    if (!v) return i;
    out[i] = static_cast<std::uint16_t>(*v);
  }
  return n;
}

const Channel* ScanData::find(std::string_view wanted) const {
  for (const Channel& c : channels_16bit()) {
    if (c.name == wanted) return &c;
  }
  for (const Channel& c : channels_8bit()) {
    if (c.name == wanted) return &c;
  }
  return nullptr;
}

Expected<ScanData, ParseError> parse_scan_data(std::span<const std::byte> payload, Encoding enc) {
  SICK_TRY(t, split_telegram(payload, enc));
  return parse_scan_data(t);
}

Expected<ScanData, ParseError> parse_scan_data(const Telegram& t) {
  if ((t.type != CommandType::kSSN && t.type != CommandType::kSRA) || t.name != "LMDscandata") {
    return Unexpected{ParseError::kUnexpectedCommand};
  }
  ParamReader r(t.params, t.encoding);
  ScanData s;
  s.type = t.type;
  ScanHeader& h = s.header;
  SICK_TRY(version, r.u(2));
  SICK_TRY(device_number, r.u(2));
  SICK_TRY(serial, r.u(4));
  SICK_TRY(status0, r.u(1));
  SICK_TRY(status1, r.u(1));
  SICK_TRY(telegram_counter, r.u(2));
  SICK_TRY(scan_counter, r.u(2));
  SICK_TRY(power_on, r.u(4));
  SICK_TRY(transmission, r.u(4));
  SICK_TRY(in0, r.u(1));
  SICK_TRY(in1, r.u(1));
  SICK_TRY(out0, r.u(1));
  SICK_TRY(out1, r.u(1));
  SICK_TRY(layer, r.u(2));
  SICK_TRY(scan_freq, r.u(4));
  SICK_TRY(meas_freq, r.u(4));
  h.version = static_cast<std::uint16_t>(version);
  h.device_number = static_cast<std::uint16_t>(device_number);
  h.serial_number = serial;
  h.device_status = {static_cast<std::uint8_t>(status0), static_cast<std::uint8_t>(status1)};
  h.telegram_counter = static_cast<std::uint16_t>(telegram_counter);
  h.scan_counter = static_cast<std::uint16_t>(scan_counter);
  h.time_since_power_on_us = power_on;
  h.time_of_transmission_us = transmission;
  h.input_status = {static_cast<std::uint8_t>(in0), static_cast<std::uint8_t>(in1)};
  h.output_status = {static_cast<std::uint8_t>(out0), static_cast<std::uint8_t>(out1)};
  h.layer_angle = static_cast<std::uint16_t>(layer);
  h.scan_frequency_centihz = scan_freq;
  h.measurement_frequency_100hz = meas_freq;

  SICK_TRY(encoders, r.u(2));
  if (encoders > kMaxEncoders) return Unexpected{ParseError::kTooManyChannels};
  s.encoder_count = static_cast<std::uint16_t>(encoders);
  for (std::uint32_t k = 0; k < encoders; ++k) {
    SICK_TRY(pos, r.u(4));
    SICK_TRY(speed, r.u(2));
    s.encoders[k] = Encoder{pos, static_cast<std::uint16_t>(speed)};
  }
  SICK_TRY(n16, read_channels(r, 2, t.encoding, s.channels16));
  s.channel16_count = n16;
  SICK_TRY(n8, read_channels(r, 1, t.encoding, s.channels8));
  s.channel8_count = n8;

  SICK_TRY(has_position, read_flag(r));
  if (has_position) {
    ScanPosition p;
    SICK_TRY(x, r.f32());
    SICK_TRY(y, r.f32());
    SICK_TRY(z, r.f32());
    SICK_TRY(rx, r.f32());
    SICK_TRY(ry, r.f32());
    SICK_TRY(rz, r.f32());
    SICK_TRY(rot, r.u(1));
    p = ScanPosition{x, y, z, rx, ry, rz, static_cast<std::uint8_t>(rot)};
    s.position = p;
  }
  SICK_TRY(has_name, read_flag(r));
  if (has_name) {
    SICK_TRY(name, r.string());
    s.name = name;
  }
  SICK_TRY(has_comment, read_flag(r));
  if (has_comment) {
    SICK_TRY(comment, r.string());
    s.comment = comment;
  }
  SICK_TRY(has_time, read_flag(r));
  if (has_time) {
    DeviceTime dt;
    SICK_TRY(year, r.u(2));
    SICK_TRY(month, r.u(1));
    SICK_TRY(day, r.u(1));
    SICK_TRY(hour, r.u(1));
    SICK_TRY(minute, r.u(1));
    SICK_TRY(second, r.u(1));
    SICK_TRY(us, r.u(4));
    dt = DeviceTime{static_cast<std::uint16_t>(year),
                    static_cast<std::uint8_t>(month),
                    static_cast<std::uint8_t>(day),
                    static_cast<std::uint8_t>(hour),
                    static_cast<std::uint8_t>(minute),
                    static_cast<std::uint8_t>(second),
                    us};
    s.time = dt;
  }
  SICK_TRY(has_event, read_flag(r));
  if (has_event) {
    ScanEvent e;
    SICK_TRY(type, r.chars(4));
    SICK_TRY(enc_pos, r.u(4));
    SICK_TRY(time_us, r.u(4));
    SICK_TRY(angle, r.i(4));
    e = ScanEvent{type, enc_pos, time_us, angle};
    s.event = e;
  }
  s.trailing_bytes = r.at_end() ? 0 : r.remaining();
  return s;
}

Expected<std::size_t, EncodeError> encode_scan_data(const ScanDataSpec& spec, Encoding enc,
                                                    std::span<std::byte> out) {
  TelegramWriter w(out, enc);
  w.command(spec.type == CommandType::kSRA ? "sRA LMDscandata" : "sSN LMDscandata");
  const ScanHeader& h = spec.header;
  w.u16(h.version).u16(h.device_number).u32(h.serial_number);
  w.u8(h.device_status[0]).u8(h.device_status[1]);
  w.u16(h.telegram_counter).u16(h.scan_counter);
  w.u32(h.time_since_power_on_us).u32(h.time_of_transmission_us);
  w.u8(h.input_status[0]).u8(h.input_status[1]).u8(h.output_status[0]).u8(h.output_status[1]);
  w.u16(h.layer_angle).u32(h.scan_frequency_centihz).u32(h.measurement_frequency_100hz);
  if (spec.encoders.size() > kMaxEncoders) return Unexpected{EncodeError::kBadValue};
  w.u16(static_cast<std::uint16_t>(spec.encoders.size()));
  for (const Encoder& e : spec.encoders) w.u32(e.position).u16(e.speed);
  for (const std::uint8_t bits : {std::uint8_t{16}, std::uint8_t{8}}) {
    std::uint16_t n = 0;
    for (const ChannelSpec& c : spec.channels) n = static_cast<std::uint16_t>(n + (c.bits == bits));
    if (n > kMaxChannels) return Unexpected{EncodeError::kBadValue};
    w.u16(n);
    for (const ChannelSpec& c : spec.channels) {
      if (c.bits != bits) continue;
      if (c.name.size() != 5 || c.values.size() > 0xFFFF) return Unexpected{EncodeError::kBadValue};
      w.chars(c.name).f32(c.scale).f32(c.offset).i32(c.start_angle_1e4deg).u16(c.step_1e4deg);
      w.u16(static_cast<std::uint16_t>(c.values.size()));
      if (bits == 16) {
        for (const std::uint16_t v : c.values) w.u16(v);
      } else {
        for (const std::uint16_t v : c.values) {
          if (v > 0xFF) return Unexpected{EncodeError::kBadValue};
          w.u8(static_cast<std::uint8_t>(v));
        }
      }
    }
  }
  w.u16(spec.position ? 1 : 0);
  if (spec.position) {
    const ScanPosition& p = *spec.position;
    w.f32(p.x).f32(p.y).f32(p.z).f32(p.rot_x).f32(p.rot_y).f32(p.rot_z).u8(p.rotation_type);
  }
  w.u16(spec.name ? 1 : 0);
  if (spec.name) w.string(*spec.name);
  w.u16(spec.comment ? 1 : 0);
  if (spec.comment) w.string(*spec.comment);
  w.u16(spec.time ? 1 : 0);
  if (spec.time) {
    const DeviceTime& t = *spec.time;
    w.u16(t.year).u8(t.month).u8(t.day).u8(t.hour).u8(t.minute).u8(t.second).u32(t.microsecond);
  }
  w.u16(spec.event ? 1 : 0);
  if (spec.event) {
    const ScanEvent& e = *spec.event;
    if (e.type.size() != 4) return Unexpected{EncodeError::kBadValue};
    w.chars(e.type).u32(e.encoder_position).u32(e.time_us).i32(e.angle_1e4deg);
  }
  return w.finish();
}

}  // namespace safetrack::drivers::sick
