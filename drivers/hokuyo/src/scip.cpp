#include "safetrack/drivers/hokuyo/scip.hpp"

namespace safetrack::drivers::hokuyo {

std::string_view to_string(ParseError e) {
  switch (e) {
    case ParseError::kEmpty:
      return "empty reply";
    case ParseError::kTruncated:
      return "truncated reply";
    case ParseError::kBadEcho:
      return "bad echo line";
    case ParseError::kUnexpectedCommand:
      return "unexpected command";
    case ParseError::kBadStatusLine:
      return "bad status line";
    case ParseError::kBadChecksum:
      return "bad checksum";
    case ParseError::kBadTimestamp:
      return "bad time stamp line";
    case ParseError::kBadEncoding:
      return "char outside the value encoding";
    case ParseError::kLineTooLong:
      return "data line longer than 64 chars";
    case ParseError::kCountMismatch:
      return "data does not match the requested steps";
    case ParseError::kStorageTooSmall:
      return "more values than the storage holds";
    case ParseError::kBadKeyValue:
      return "bad KEY:value line";
    case ParseError::kMissingKey:
      return "required PP key missing";
    case ParseError::kBadNumber:
      return "bad decimal number";
    case ParseError::kInconsistentParams:
      return "inconsistent PP parameters";
    case ParseError::kErrorStatus:
      return "error status instead of the expected reply";
  }
  return "?";
}

std::string_view to_string(StatusKind k) {
  switch (k) {
    case StatusKind::kOk:
      return "ok";
    case StatusKind::kDataFollows:
      return "data follows";
    case StatusKind::kParameterError:
      return "parameter error";
    case StatusKind::kUnknownCommand:
      return "unknown command";
    case StatusKind::kLaserOff:
      return "laser off or command denied";
    case StatusKind::kStopped:
      return "measurement stopped";
    case StatusKind::kHardwareFault:
      return "hardware fault";
    case StatusKind::kResumed:
      return "resumed after an error";
    case StatusKind::kUnrecognised:
      return "unrecognised status";
  }
  return "?";
}

std::string_view to_string(CommandError e) {
  switch (e) {
    case CommandError::kStepOutOfRange:
      return "step out of range";
    case CommandError::kClusterTooLarge:
      return "cluster count above 99";
    case CommandError::kSkipTooLarge:
      return "scan skip above 9";
    case CommandError::kCountTooLarge:
      return "scan count above 99";
    case CommandError::kBadTag:
      return "bad command tag";
  }
  return "?";
}

namespace {

bool is_digit(char c) {
  return c >= '0' && c <= '9';
}

}  // namespace

StatusKind classify_status(std::string_view command, std::array<char, 2> code) {
  const char a = code[0];
  const char b = code[1];
  if (command == "BM") {
    // BM: 01 = the laser cannot be switched on (malfunction), 02 = already on.
    if (a == '0' && b == '1') return StatusKind::kHardwareFault;
    if (a == '0' && b == '2') return StatusKind::kOk;
  }
  if (a == '0' && b == '0') return StatusKind::kOk;
  if (a == '9' && b == '9') return StatusKind::kDataFollows;
  if (a == '0' && b == 'E') return StatusKind::kUnknownCommand;
  if (!is_digit(a) || !is_digit(b)) return StatusKind::kUnrecognised;
  const int n = (a - '0') * 10 + (b - '0');
  if (n >= 1 && n <= 7) return StatusKind::kParameterError;
  if (n == 10) return StatusKind::kLaserOff;
  if (n >= 21 && n <= 49) return StatusKind::kStopped;
  if (n >= 50 && n <= 97) return StatusKind::kHardwareFault;
  if (n == 98) return StatusKind::kResumed;
  return StatusKind::kUnrecognised;
}

std::string_view command_text(SimpleCommand c) {
  switch (c) {
    case SimpleCommand::kVersion:
      return "VV";
    case SimpleCommand::kParameters:
      return "PP";
    case SimpleCommand::kState:
      return "II";
    case SimpleCommand::kLaserOn:
      return "BM";
    case SimpleCommand::kLaserOff:
      return "QT";
    case SimpleCommand::kReset:
      return "RS";
    case SimpleCommand::kPartialReset:
      return "RT";
    case SimpleCommand::kTimeAdjustEnter:
      return "TM0";
    case SimpleCommand::kTimeAdjustRead:
      return "TM1";
    case SimpleCommand::kTimeAdjustLeave:
      return "TM2";
  }
  return "";
}

std::string_view command_text(ScanCommand c) {
  switch (c) {
    case ScanCommand::kMD:
      return "MD";
    case ScanCommand::kMS:
      return "MS";
    case ScanCommand::kME:
      return "ME";
    case ScanCommand::kGD:
      return "GD";
    case ScanCommand::kGS:
      return "GS";
    case ScanCommand::kGE:
      return "GE";
  }
  return "";
}

namespace {

class CommandBuilder {
 public:
  void text(std::string_view s) {
    for (const char c : s) out_.bytes[out_.size++] = c;
  }
  void number(unsigned v, int digits) {
    for (int i = digits - 1; i >= 0; --i) {
      out_.bytes[out_.size + static_cast<std::size_t>(i)] = static_cast<char>('0' + v % 10);
      v /= 10;
    }
    out_.size = static_cast<std::uint8_t>(out_.size + digits);
  }
  Expected<CommandBytes, CommandError> finish(std::string_view tag) {
    if (tag.size() > kMaxTagChars) return Unexpected{CommandError::kBadTag};
    for (const char c : tag) {
      if (c < 0x21 || c > 0x7E || c == ';') return Unexpected{CommandError::kBadTag};
    }
    if (!tag.empty()) {
      text(";");
      text(tag);
    }
    text("\n");
    return out_;
  }

 private:
  CommandBytes out_;
};

}  // namespace

Expected<CommandBytes, CommandError> encode_command(SimpleCommand c, std::string_view tag) {
  CommandBuilder b;
  b.text(command_text(c));
  return b.finish(tag);
}

Expected<CommandBytes, CommandError> encode_command(const ScanRequest& r, std::string_view tag) {
  if (r.start_step > 9999 || r.end_step > 9999 || r.end_step < r.start_step) {
    return Unexpected{CommandError::kStepOutOfRange};
  }
  if (r.cluster > 99) return Unexpected{CommandError::kClusterTooLarge};
  CommandBuilder b;
  b.text(command_text(r.command));
  b.number(r.start_step, 4);
  b.number(r.end_step, 4);
  b.number(r.cluster, 2);
  if (is_continuous(r.command)) {
    if (r.skip > 9) return Unexpected{CommandError::kSkipTooLarge};
    if (r.scan_count > 99) return Unexpected{CommandError::kCountTooLarge};
    b.number(r.skip, 1);
    b.number(r.scan_count, 2);
  }
  return b.finish(tag);
}

}  // namespace safetrack::drivers::hokuyo
