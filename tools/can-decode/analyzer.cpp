#include "analyzer.hpp"

#include <cinttypes>
#include <cmath>

namespace safetrack::tools::can_decode {
namespace {

namespace can = safetrack::ipc::can;

std::string format(const char* fmt, auto... args) {
  char buf[256];
  const int n = std::snprintf(buf, sizeof buf, fmt, args...);
  return std::string(buf, n < 0                                      ? 0
                          : static_cast<std::size_t>(n) < sizeof buf ? n
                                                                     : sizeof buf - 1);
}

std::string stamp_text(std::int64_t ns) {
  return format("%" PRId64 ".%06" PRId64, ns / 1'000'000'000, (ns % 1'000'000'000) / 1000);
}

std::string hex_bytes(const can::CanFrame& f) {
  std::string s;
  for (std::size_t i = 0; i < f.length; ++i) s += format("%02X", f.data[i]);
  return s;
}

std::string value_or_none(double v, const char* fmt) {
  return std::isinf(v) ? std::string("none") : format(fmt, v);
}

std::string fault_names(std::uint32_t bits) {
  std::string s;
  for (unsigned r = 1; r <= 9; ++r) {
    if (bits & (1U << r)) {
      if (!s.empty()) s += ',';
      s += can::reason_name(static_cast<can::SafetyReason>(r));
    }
  }
  return s.empty() ? "-" : s;
}

std::string_view health_name(can::HealthState h) {
  switch (h) {
    case can::HealthState::kOk:
      return "ok";
    case can::HealthState::kDegraded:
      return "degraded";
    case can::HealthState::kFault:
      return "fault";
  }
  return "invalid";
}

}  // namespace

Analyzer::Analyzer(const AnalyzerOptions& options, std::FILE* out)
    : options_(options),
      out_(out),
      checker_(can::FrameCheckerParams{
          options.safety_data_id,
          static_cast<std::int64_t>(options.max_gap_ms * 1e6),
          options.max_lost,
      }) {}

void Analyzer::print(const std::string& line) {
  if (options_.print_frames && out_ != nullptr) {
    std::fputs(line.c_str(), out_);
    std::fputc('\n', out_);
  }
}

void Analyzer::on_unparsable(std::string_view what) {
  ++summary_.decode_errors;
  print("ERROR " + std::string(what));
}

can::CanFrame to_frame(const can::CandumpRecord& r) {
  can::CanFrame f;
  f.id = r.can_id;
  f.extended = r.extended && !r.error_frame;
  f.error_frame = r.error_frame;
  f.length = static_cast<std::uint8_t>(r.length > 8 ? 8 : r.length);
  for (std::size_t i = 0; i < f.length; ++i) f.data[i] = r.data[i];
  return f;
}

void Analyzer::on_log_line(std::string_view line, std::size_t line_no) {
  if (can::is_candump_comment(line)) return;
  auto rec = can::parse_candump_line(line);
  if (!rec) {
    on_unparsable("line " + std::to_string(line_no) + ": " + rec.error());
    return;
  }
  // Safety and status frames are classic data frames: an FD or remote frame with their id is an
  // error, any other is just traffic.
  if ((rec->fd || rec->remote) && !rec->extended &&
      (rec->can_id == options_.safety_id || rec->can_id == options_.status_id)) {
    on_unparsable("line " + std::to_string(line_no) +
                  ": CAN FD or remote frame with a safetrack id");
    return;
  }
  on_frame(rec->stamp_ns, rec->interface, to_frame(*rec));
}

void Analyzer::on_frame(std::int64_t stamp_ns, std::string_view interface, const can::CanFrame& f) {
  if (summary_.first_ns == 0) summary_.first_ns = stamp_ns;
  summary_.last_ns = stamp_ns;
  std::string head = stamp_text(stamp_ns) + " " + std::string(interface) + " ";
  if (f.error_frame) {
    ++summary_.error_frames;
    const can::ErrorFrameInfo e = can::classify_error_frame(f);
    print(head + format("%08X", f.id) + " ERROR_FRAME" + (e.bus_off ? " bus_off" : "") +
          (e.restarted ? " restarted" : "") + (e.error_passive ? " error_passive" : "") +
          (e.error_warning ? " error_warning" : "") + (e.no_ack ? " no_ack" : "") +
          (e.bus_error ? " bus_error" : "") + (e.tx_timeout ? " tx_timeout" : ""));
    return;
  }
  if (!f.extended && f.id == options_.safety_id) {
    safety(stamp_ns, head + format("%03X", f.id), f);
  } else if (!f.extended && f.id == options_.status_id) {
    status(head + format("%03X", f.id), f);
  } else {
    ++summary_.other_frames;
    print(head + (f.extended ? format("%08X", f.id) : format("%03X", f.id)) + " other " +
          hex_bytes(f));
  }
}

void Analyzer::safety(std::int64_t stamp_ns, const std::string& head, const can::CanFrame& f) {
  ++summary_.safety_frames;
  std::string timing;
  if (have_safety_) {
    const double gap_ms = static_cast<double>(stamp_ns - last_safety_ns_) / 1e6;
    if (summary_.gaps == 0 || gap_ms > summary_.max_gap_ms) summary_.max_gap_ms = gap_ms;
    if (summary_.gaps == 0 || gap_ms < summary_.min_gap_ms) summary_.min_gap_ms = gap_ms;
    summary_.gap_sum_ms += gap_ms;
    ++summary_.gaps;
    timing = format(" gap=%.2fms", gap_ms);
    if (gap_ms > options_.max_gap_ms || (options_.min_gap_ms > 0 && gap_ms < options_.min_gap_ms)) {
      ++summary_.timing_errors;
      timing += " TIMING_ERROR";
    }
  }
  have_safety_ = true;
  last_safety_ns_ = stamp_ns;

  const can::FrameCheck check = checker_.on_frame(f.bytes(), stamp_ns);
  if (check.status == can::FrameStatus::kCorrupted) {
    if (check.decode_error == can::DecodeError::kCrcMismatch) {
      ++summary_.crc_errors;
    } else {
      ++summary_.decode_errors;
    }
    print(head + " safety " + hex_bytes(f) + " CORRUPTED " +
          std::string(can::to_string(check.decode_error)) + timing);
    return;
  }
  const can::SafetyFrameData& d = check.frame.data;
  ++summary_.commands[static_cast<unsigned>(d.command)];
  std::string verdict(can::to_string(check.status));
  switch (check.status) {
    case can::FrameStatus::kRepeated:
    case can::FrameStatus::kWrongSequence:
    case can::FrameStatus::kOkSomeLost:
      ++summary_.counter_errors;
      summary_.lost += check.lost;
      verdict = "COUNTER_ERROR " + verdict;
      if (check.lost > 0) verdict += format(" lost=%u", static_cast<unsigned>(check.lost));
      break;
    default:
      break;
  }
  print(head + format(" safety ctr=%u ", static_cast<unsigned>(check.frame.counter)) +
        std::string(can::command_name(d.command)) + format(" speed=%.3f", d.speed_scale) +
        " dist=" + value_or_none(d.min_distance_m, "%.2fm") +
        " ttc=" + value_or_none(d.time_to_collision_s, "%.2fs") +
        " age=" + value_or_none(d.data_age_ms, "%.0fms") + " faults=" + fault_names(d.fault_bits) +
        timing + " " + verdict);
}

void Analyzer::status(const std::string& head, const can::CanFrame& f) {
  ++summary_.status_frames;
  auto decoded = can::decode_status(f.bytes(), options_.status_data_id);
  if (!decoded) {
    if (decoded.error() == can::DecodeError::kCrcMismatch) {
      ++summary_.crc_errors;
    } else {
      ++summary_.decode_errors;
    }
    print(head + " status " + hex_bytes(f) + " CORRUPTED " +
          std::string(can::to_string(decoded.error())));
    return;
  }
  const can::StatusFrameData& d = decoded->data;
  std::string verdict = "ok";
  if (have_status_) {
    const unsigned delta =
        (decoded->counter + can::kCounterModulo - last_status_counter_) % can::kCounterModulo;
    if (delta != 1) {
      ++summary_.counter_errors;
      verdict = format("COUNTER_ERROR delta=%u", delta);
    }
  }
  have_status_ = true;
  last_status_counter_ = decoded->counter;
  print(head + format(" status ctr=%u health=", static_cast<unsigned>(decoded->counter)) +
        std::string(health_name(d.health)) +
        format(" sensors=0x%02X/0x%02X", static_cast<unsigned>(d.sensors_ok),
               static_cast<unsigned>(d.sensors_configured)) +
        " cmd_age=" + value_or_none(d.command_age_ms, "%.0fms") +
        " reason=" + std::string(can::reason_name(d.reason)) +
        format(" safety_ctr=%u ", static_cast<unsigned>(d.safety_counter)) +
        (d.unsafe_for_robot_use ? "UNSAFE_FOR_ROBOT_USE " : "") + verdict);
}

std::string Analyzer::summary_line() const {
  const Summary& s = summary_;
  const double mean = s.gaps > 0 ? s.gap_sum_ms / static_cast<double>(s.gaps) : 0.0;
  return format("summary: safety_frames=%" PRIu64 " status_frames=%" PRIu64 " other_frames=%" PRIu64
                " error_frames=%" PRIu64 " crc_errors=%" PRIu64 " decode_errors=%" PRIu64,
                s.safety_frames, s.status_frames, s.other_frames, s.error_frames, s.crc_errors,
                s.decode_errors) +
         format(" counter_errors=%" PRIu64 " lost=%" PRIu64 " timing_errors=%" PRIu64
                " min_gap_ms=%.2f mean_gap_ms=%.2f max_gap_ms=%.2f",
                s.counter_errors, s.lost, s.timing_errors, s.min_gap_ms, mean, s.max_gap_ms) +
         format(" run=%" PRIu64 " slow=%" PRIu64 " protective_stop=%" PRIu64, s.commands[0],
                s.commands[1], s.commands[2]) +
         " first=" + stamp_text(s.first_ns) + " last=" + stamp_text(s.last_ns) +
         (s.safety_frames < options_.min_frames ? " too_few_frames" : "") +
         " result=" + (ok() ? "ok" : "fail");
}

}  // namespace safetrack::tools::can_decode
