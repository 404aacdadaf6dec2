#include "safetrack/daemon/config_archive.hpp"

#include <fmt/format.h>
#include <yaml-cpp/depthguard.h>
#include <yaml-cpp/eventhandler.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <system_error>

namespace safetrack::daemon {
namespace {

template <typename... Fs>
struct Overloaded : Fs... {
  using Fs::operator()...;
};
template <typename... Fs>
Overloaded(Fs...) -> Overloaded<Fs...>;

SourceMark to_source_mark(const YAML::Mark& m) {
  if (m.line < 0 || m.column < 0) return {};
  return SourceMark{m.line + 1, m.column + 1};
}

bool is_plain(const YAML::Node& n) {
  return n.Tag() == "?";
}

/// "a mapping", "a list", "null", "'abc'", "the quoted string \"20\"" - for "got ..." messages.
std::string describe(const YAML::Node& n) {
  switch (n.Type()) {
    case YAML::NodeType::Null:
    case YAML::NodeType::Undefined:
      return "nothing (null)";
    case YAML::NodeType::Map:
      return "a mapping";
    case YAML::NodeType::Sequence:
      return "a list";
    case YAML::NodeType::Scalar:
      break;
  }
  if (is_plain(n)) return fmt::format("'{}'", n.Scalar());
  return fmt::format("the string \"{}\"", n.Scalar());
}

std::string join(std::span<const std::string_view> words, std::string_view sep) {
  std::string out;
  for (std::size_t i = 0; i < words.size(); ++i) {
    if (i > 0) out += sep;
    out += words[i];
  }
  return out;
}

std::size_t edit_distance(std::string_view a, std::string_view b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diag = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      const bool same = std::tolower(static_cast<unsigned char>(a[i - 1])) ==
                        std::tolower(static_cast<unsigned char>(b[j - 1]));
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (same ? 0U : 1U)});
      diag = up;
    }
  }
  return row[b.size()];
}

/// Parses a whole string as a decimal integer ("+5" and "-5" allowed).
template <typename Int>
std::errc parse_integer(std::string_view text, Int& out) {
  if (!text.empty() && text.front() == '+') text.remove_prefix(1);
  if (text.empty()) return std::errc::invalid_argument;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), out);
  if (ec != std::errc{}) return ec;
  return end == text.data() + text.size() ? std::errc{} : std::errc::invalid_argument;
}

/// Parses a whole string as a decimal floating-point number. YAML's .inf/.nan are numbers too.
std::optional<double> parse_double(std::string_view text) {
  if (text == ".inf" || text == ".Inf" || text == ".INF" || text == "+.inf") {
    return std::numeric_limits<double>::infinity();
  }
  if (text == "-.inf" || text == "-.Inf" || text == "-.INF") {
    return -std::numeric_limits<double>::infinity();
  }
  if (text == ".nan" || text == ".NaN" || text == ".NAN") {
    return std::numeric_limits<double>::quiet_NaN();
  }
  if (!text.empty() && text.front() == '+') text.remove_prefix(1);
  if (text.empty()) return std::nullopt;
  // from_chars accepts "inf"/"nan" and hex only with flags; reject words explicitly.
  if (std::any_of(text.begin(), text.end(), [](char c) {
        return std::isalpha(static_cast<unsigned char>(c)) && c != 'e' && c != 'E';
      })) {
    return std::nullopt;
  }
  double v = 0.0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (ec != std::errc{} || end != text.data() + text.size()) return std::nullopt;
  return v;
}

std::string range_requirement(const Bounds& b, std::string_view unit) {
  const std::string text = bounds_text(b, unit);
  if (text.empty()) return {};
  const bool two_sided = std::isfinite(b.min) && std::isfinite(b.max);
  return two_sided ? "must be in " + text : "must be " + text;
}

std::string format_value(const ParamValue& value) {
  return std::visit(
      Overloaded{
          [](bool b) -> std::string { return b ? "true" : "false"; },
          [](std::int64_t v) { return std::to_string(v); },
          [](std::uint64_t v) { return std::to_string(v); },
          [](double v) { return format_number(v); },
          [](const std::string& s) { return fmt::format("\"{}\"", s); },
          [](const std::filesystem::path& p) { return fmt::format("\"{}\"", p.string()); },
          [](const std::vector<std::int64_t>& list) {
            return fmt::format("[{}]", fmt::join(list, ", "));
          },
          [](const EnumChoice& e) { return std::string(e.names[e.index]); },
      },
      value);
}

}  // namespace

// -----------------------------------------------------------------------------------------------
// Free helpers

std::string_view unit_of(std::string_view description) {
  if (description.empty() || description.back() != ']') return {};
  const auto open = description.rfind('[');
  if (open == std::string_view::npos) return {};
  return description.substr(open + 1, description.size() - open - 2);
}

std::string format_number(double value) {
  return fmt::format("{}", value);
}

std::string bounds_text(const Bounds& b, std::string_view unit) {
  const bool has_min = std::isfinite(b.min);
  const bool has_max = std::isfinite(b.max);
  const std::string suffix = unit.empty() ? std::string{} : fmt::format(" {}", unit);
  if (has_min && has_max) {
    return fmt::format("{}{}, {}{}{}", (b.open & Bounds::kOpenMin) ? "(" : "[",
                       format_number(b.min), format_number(b.max),
                       (b.open & Bounds::kOpenMax) ? ")" : "]", suffix);
  }
  if (has_min) {
    return fmt::format("{} {}{}", (b.open & Bounds::kOpenMin) ? ">" : ">=", format_number(b.min),
                       suffix);
  }
  if (has_max) {
    return fmt::format("{} {}{}", (b.open & Bounds::kOpenMax) ? "<" : "<=", format_number(b.max),
                       suffix);
  }
  return {};
}

std::optional<std::string_view> closest_match(std::string_view word,
                                              std::span<const std::string_view> candidates) {
  std::optional<std::string_view> best;
  std::size_t best_distance = std::numeric_limits<std::size_t>::max();
  for (const std::string_view c : candidates) {
    const std::size_t d = edit_distance(word, c);
    if (d < best_distance) {
      best_distance = d;
      best = c;
    }
  }
  // A likely typo: at most 2 edits, and fewer than half of the word changed.
  if (best && best_distance <= 2 && best_distance * 2 < std::max(word.size(), best->size())) {
    return best;
  }
  // A key without its unit suffix ("rate" for "rate_hz"), or with a wrong one.
  if (word.size() >= 3) {
    for (const std::string_view c : candidates) {
      if (c.size() >= 3 && (c.starts_with(word) || word.starts_with(c))) return c;
    }
  }
  return std::nullopt;
}

std::string_view to_string(ConfigErrorKind kind) {
  switch (kind) {
    case ConfigErrorKind::kFileNotFound:
      return "file not found";
    case ConfigErrorKind::kCannotRead:
      return "cannot read";
    case ConfigErrorKind::kSyntax:
      return "syntax error";
    case ConfigErrorKind::kUnknownKey:
      return "unknown key";
    case ConfigErrorKind::kDuplicateKey:
      return "duplicate key";
    case ConfigErrorKind::kWrongType:
      return "wrong type";
    case ConfigErrorKind::kOutOfRange:
      return "out of range";
    case ConfigErrorKind::kBadFormat:
      return "bad format";
    case ConfigErrorKind::kMissingRequired:
      return "missing required key";
    case ConfigErrorKind::kNotAllowed:
      return "not allowed";
    case ConfigErrorKind::kDuplicateName:
      return "duplicate name";
    case ConfigErrorKind::kInconsistent:
      return "inconsistent";
    case ConfigErrorKind::kUnsafe:
      return "unsafe for robot use";
  }
  return "?";
}

namespace {
/// `text` with control characters escaped: one error is one line of the log, whatever a value
/// in the file contains (a sensor name "fr\nont" split its error over two lines).
std::string one_line(std::string_view text) {
  std::string out;
  for (const char ch : text) {
    const auto u = static_cast<unsigned char>(ch);
    if (ch == '\n') {
      out += "\\n";
    } else if (ch == '\r') {
      out += "\\r";
    } else if (ch == '\t') {
      out += "\\t";
    } else if (u < 0x20 || u == 0x7F) {
      out += fmt::format("\\x{:02x}", u);
    } else {
      out += ch;
    }
  }
  return out;
}
}  // namespace

std::string ConfigError::to_string() const {
  std::string out;
  if (!file.empty()) out += one_line(file) + ":";
  if (mark.line > 0) out += fmt::format("{}:{}:", mark.line, mark.column);
  if (!out.empty()) out += " ";
  if (!path.empty()) out += one_line(path) + ": ";
  out += one_line(message);
  return out;
}

// -----------------------------------------------------------------------------------------------
// YamlReader

namespace {

/// A map being read: which of its keys the Params declared, to find unknown ones.
struct Frame {
  YAML::Node node;  ///< a map, or an undefined node for an absent section
  SourceMark mark;
  std::vector<std::string_view> known;
};

/// The current key path, both as written in errors ("sensors[1].rate_hz") and normalised for
/// the schema ("sensors[].rate_hz").
class KeyPath {
 public:
  void push_key(std::string_view key) {
    stack_.emplace_back(path_.size(), normal_.size());
    if (!path_.empty()) {
      path_ += '.';
      normal_ += '.';
    }
    path_ += key;
    normal_ += key;
  }
  void push_index(std::size_t i) {
    stack_.emplace_back(path_.size(), normal_.size());
    path_ += fmt::format("[{}]", i);
    normal_ += "[]";
  }
  void pop() {
    path_.resize(stack_.back().first);
    normal_.resize(stack_.back().second);
    stack_.pop_back();
  }
  const std::string& path() const { return path_; }
  const std::string& normal() const { return normal_; }
  std::string child(std::string_view key) const {
    return path_.empty() ? std::string(key) : fmt::format("{}.{}", path_, key);
  }

 private:
  std::string path_;
  std::string normal_;
  std::vector<std::pair<std::size_t, std::size_t>> stack_;
};

/// Where a second YAML document starts, if there is one: at most two documents are parsed, each
/// into nothing (events are ignored), so this ends whatever yaml-cpp's document loop does.
std::optional<YAML::Mark> second_document(const std::string& text) {
  struct DocumentStarts final : YAML::EventHandler {
    std::optional<YAML::Mark> second;
    int documents{0};
    void OnDocumentStart(const YAML::Mark& mark) override {
      if (++documents == 2) second = mark;
    }
    void OnDocumentEnd() override {}
    void OnNull(const YAML::Mark&, YAML::anchor_t) override {}
    void OnAlias(const YAML::Mark&, YAML::anchor_t) override {}
    void OnScalar(const YAML::Mark&, const std::string&, YAML::anchor_t,
                  const std::string&) override {}
    void OnSequenceStart(const YAML::Mark&, const std::string&, YAML::anchor_t,
                         YAML::EmitterStyle::value) override {}
    void OnSequenceEnd() override {}
    void OnMapStart(const YAML::Mark&, const std::string&, YAML::anchor_t,
                    YAML::EmitterStyle::value) override {}
    void OnMapEnd() override {}
  };
  std::istringstream in(text);
  YAML::Parser parser(in);
  DocumentStarts starts;
  while (starts.documents < 2 && parser.HandleNextDocument(starts)) {
  }
  return starts.second;
}

}  // namespace

struct YamlReader::Impl {
  std::filesystem::path base_dir;
  std::string file_name;
  bool parsed{false};
  bool loaded{false};
  YAML::Node root;
  KeyPath path;
  std::vector<Frame> frames;
  std::vector<YAML::Node> lists;
  std::vector<ConfigError> errors;
  std::map<std::string, SourceMark, std::less<>> marks;
  std::set<std::string> present;

  void error(ConfigErrorKind kind, std::string at, std::string message, SourceMark mark) {
    errors.push_back(ConfigError{kind, std::move(at), std::move(message), file_name, mark});
  }
  void error_here(ConfigErrorKind kind, std::string message, SourceMark mark) {
    error(kind, path.path(), std::move(message), mark);
  }

  /// Looks `key` up in the current map and declares it known. Returns (key node, value node).
  std::optional<std::pair<YAML::Node, YAML::Node>> find(std::string_view key) {
    Frame& f = frames.back();
    f.known.push_back(key);
    if (!f.node.IsDefined() || !f.node.IsMap()) return std::nullopt;
    for (auto it = f.node.begin(); it != f.node.end(); ++it) {
      if (it->first.IsScalar() && it->first.Scalar() == key) {
        return std::pair{it->first, it->second};
      }
    }
    return std::nullopt;
  }

  /// Records that the current path is present, at `key`'s position.
  void mark_present(const YAML::Node& key) {
    marks.emplace(path.path(), to_source_mark(key.Mark()));
    present.insert(path.normal());
  }

  void push_frame(const YAML::Node& node) {
    frames.push_back(Frame{node, to_source_mark(node.Mark()), {}});
  }

  /// Leaves the current map, reporting its unknown and duplicate keys.
  void pop_frame() {
    const Frame& f = frames.back();
    if (f.node.IsDefined() && f.node.IsMap()) {
      std::map<std::string, int, std::less<>> first_line;
      for (auto it = f.node.begin(); it != f.node.end(); ++it) {
        const SourceMark key_mark = to_source_mark(it->first.Mark());
        if (!it->first.IsScalar()) {
          error_here(ConfigErrorKind::kWrongType,
                     "keys must be plain words, got " + describe(it->first), key_mark);
          continue;
        }
        const std::string& key = it->first.Scalar();
        if (const auto seen = first_line.find(key); seen != first_line.end()) {
          error(ConfigErrorKind::kDuplicateKey, path.child(key),
                fmt::format("duplicate key (first given at line {})", seen->second), key_mark);
          continue;
        }
        first_line.emplace(key, key_mark.line);
        if (std::find(f.known.begin(), f.known.end(), key) != f.known.end()) continue;
        std::string message = "unknown key";
        if (const auto guess = closest_match(key, f.known)) {
          message += fmt::format(" (did you mean '{}'?)", *guess);
        } else if (f.known.empty()) {
          message += " (this section takes no keys)";
        } else {
          message += fmt::format("; expected one of: {}", join(f.known, ", "));
        }
        error(ConfigErrorKind::kUnknownKey, path.child(key), std::move(message), key_mark);
      }
    }
    frames.pop_back();
  }

  /// Enters the sub-map at the current path: false when absent, null (= defaults) or no map.
  bool enter_map(const YAML::Node& key, const YAML::Node& value) {
    mark_present(key);
    if (value.IsNull()) return false;  // "section:" with nothing: keep all defaults
    if (!value.IsMap()) {
      error_here(ConfigErrorKind::kWrongType, "expected a mapping of keys, got " + describe(value),
                 to_source_mark(value.Mark()));
      return false;
    }
    push_frame(value);
    return true;
  }

  bool read(const FieldSpec& spec, const YAML::Node& value, SourceMark mark, ParamValue& out);
  bool read_scalar_text(const YAML::Node& value, SourceMark mark, std::string_view expected,
                        bool allow_quoted, std::string& text);
  bool check_number(const FieldSpec& spec, double v, std::string_view text, SourceMark mark);
  std::optional<std::int64_t> read_signed(const FieldSpec& spec, const YAML::Node& value,
                                          SourceMark mark);
};

bool YamlReader::Impl::read_scalar_text(const YAML::Node& value, SourceMark mark,
                                        std::string_view expected, bool allow_quoted,
                                        std::string& text) {
  // Quoting (or an explicit !!str tag) makes a scalar a string: "20" is no number.
  const bool is_string =
      value.IsScalar() && !is_plain(value) &&
      (value.Tag() == "!" || value.Tag().find("yaml.org,2002:str") != std::string::npos);
  if (!value.IsScalar() || (is_string && !allow_quoted)) {
    error_here(ConfigErrorKind::kWrongType,
               fmt::format("expected {}, got {}", expected, describe(value)), mark);
    return false;
  }
  text = value.Scalar();
  return true;
}

bool YamlReader::Impl::check_number(const FieldSpec& spec, double v, std::string_view text,
                                    SourceMark mark) {
  if (!std::isfinite(v)) {
    error_here(ConfigErrorKind::kOutOfRange, fmt::format("must be a finite number, got {}", text),
               mark);
    return false;
  }
  if (!spec.bounds.contains(v)) {
    error_here(
        ConfigErrorKind::kOutOfRange,
        fmt::format("{}, got {}", range_requirement(spec.bounds, unit_of(spec.description)), text),
        mark);
    return false;
  }
  if (spec.rule.check != nullptr && !spec.rule.check->holds(v)) {
    error_here(ConfigErrorKind::kOutOfRange,
               fmt::format("must be {}, got {}", spec.rule.check->description, text), mark);
    return false;
  }
  return true;
}

std::optional<std::int64_t> YamlReader::Impl::read_signed(const FieldSpec& spec,
                                                          const YAML::Node& value,
                                                          SourceMark mark) {
  std::string text;
  if (!read_scalar_text(value, mark, "an integer", false, text)) return std::nullopt;
  std::int64_t v = 0;
  const std::errc ec = parse_integer(text, v);
  if (ec == std::errc::result_out_of_range) {
    error_here(
        ConfigErrorKind::kOutOfRange,
        fmt::format("{}, got {}", range_requirement(spec.bounds, unit_of(spec.description)), text),
        mark);
    return std::nullopt;
  }
  if (ec != std::errc{}) {
    error_here(ConfigErrorKind::kWrongType, fmt::format("expected an integer, got '{}'", text),
               mark);
    return std::nullopt;
  }
  if (!check_number(spec, static_cast<double>(v), text, mark)) return std::nullopt;
  return v;
}

bool YamlReader::Impl::read(const FieldSpec& spec, const YAML::Node& value, SourceMark mark,
                            ParamValue& out) {
  return std::visit(
      Overloaded{
          [&](bool& b) {
            std::string text;
            if (!read_scalar_text(value, mark, "true or false", false, text)) return false;
            if (text == "true" || text == "True" || text == "TRUE") {
              b = true;
            } else if (text == "false" || text == "False" || text == "FALSE") {
              b = false;
            } else {
              error_here(ConfigErrorKind::kWrongType,
                         fmt::format("expected true or false, got '{}'", text), mark);
              return false;
            }
            return true;
          },
          [&](std::int64_t& v) {
            const auto r = read_signed(spec, value, mark);
            if (r) v = *r;
            return r.has_value();
          },
          [&](std::uint64_t& v) {
            std::string text;
            if (!read_scalar_text(value, mark, "an unsigned integer", false, text)) return false;
            std::uint64_t u = 0;
            std::errc ec = parse_integer(text, u);
            if (ec != std::errc{} && !text.empty() && text.front() == '-') {
              std::int64_t negative = 0;
              if (parse_integer(text, negative) == std::errc{}) ec = std::errc::result_out_of_range;
            }
            if (ec == std::errc::result_out_of_range) {
              const std::string req = range_requirement(spec.bounds, unit_of(spec.description));
              // Too big for 64 bits is no negative number: say which limit it broke.
              const bool below = text.front() == '-' || std::isfinite(spec.bounds.max);
              const std::string limit =
                  below ? (req.empty() ? std::string("must be >= 0") : req)
                        : fmt::format("must be <= {}", std::numeric_limits<std::uint64_t>::max());
              error_here(ConfigErrorKind::kOutOfRange, fmt::format("{}, got {}", limit, text),
                         mark);
              return false;
            }
            if (ec != std::errc{}) {
              error_here(ConfigErrorKind::kWrongType,
                         fmt::format("expected an unsigned integer, got '{}'", text), mark);
              return false;
            }
            if (!check_number(spec, static_cast<double>(u), text, mark)) return false;
            v = u;
            return true;
          },
          [&](double& d) {
            std::string text;
            if (!read_scalar_text(value, mark, "a number", false, text)) return false;
            const auto parsed_value = parse_double(text);
            if (!parsed_value) {
              error_here(ConfigErrorKind::kWrongType,
                         fmt::format("expected a number, got '{}'", text), mark);
              return false;
            }
            if (!check_number(spec, *parsed_value, text, mark)) return false;
            d = *parsed_value;
            return true;
          },
          [&](std::string& s) {
            std::string text;
            if (!read_scalar_text(value, mark, "a string", true, text)) return false;
            if (spec.rule.format != nullptr && !spec.rule.format->matches(text)) {
              error_here(
                  ConfigErrorKind::kBadFormat,
                  fmt::format("must match {}, got \"{}\"", spec.rule.format->description, text),
                  mark);
              return false;
            }
            s = std::move(text);
            return true;
          },
          [&](std::filesystem::path& p) {
            std::string text;
            if (!read_scalar_text(value, mark, "a file path", true, text)) return false;
            if (text.empty()) {
              p.clear();
              return true;
            }
            std::filesystem::path resolved = text;
            if (resolved.is_relative()) resolved = base_dir / resolved;
            resolved = resolved.lexically_normal();
            std::error_code ec;
            const auto status = std::filesystem::status(resolved, ec);
            if (!std::filesystem::exists(status)) {
              error_here(ConfigErrorKind::kFileNotFound,
                         fmt::format("file '{}' not found", resolved.string()), mark);
              return false;
            }
            if (!std::filesystem::is_regular_file(status)) {
              error_here(ConfigErrorKind::kCannotRead,
                         fmt::format("'{}' is not a regular file", resolved.string()), mark);
              return false;
            }
            p = std::move(resolved);
            return true;
          },
          [&](std::vector<std::int64_t>& list) {
            if (!value.IsSequence()) {
              error_here(ConfigErrorKind::kWrongType,
                         fmt::format("expected a list of integers, got {}", describe(value)), mark);
              return false;
            }
            std::vector<std::int64_t> items;
            bool ok = true;
            for (std::size_t i = 0; i < value.size(); ++i) {
              path.push_index(i);
              const YAML::Node item = value[i];
              if (const auto v = read_signed(spec, item, to_source_mark(item.Mark()))) {
                items.push_back(*v);
              } else {
                ok = false;
              }
              path.pop();
            }
            if (ok) list = std::move(items);
            return ok;
          },
          [&](EnumChoice& e) {
            std::string text;
            if (!read_scalar_text(value, mark, "one of " + join(e.names, ", "), true, text)) {
              return false;
            }
            for (std::size_t i = 0; i < e.names.size(); ++i) {
              if (e.names[i] == text) {
                e.index = i;
                return true;
              }
            }
            std::string message =
                fmt::format("must be one of {}; got '{}'", join(e.names, ", "), text);
            if (const auto guess = closest_match(text, e.names)) {
              message += fmt::format(" (did you mean '{}'?)", *guess);
            }
            error_here(ConfigErrorKind::kBadFormat, std::move(message), mark);
            return false;
          },
      },
      out);
}

YamlReader::YamlReader(std::string_view yaml, std::filesystem::path base_dir, std::string file_name)
    : impl_(std::make_unique<Impl>()) {
  impl_->base_dir = std::move(base_dir);
  impl_->file_name = std::move(file_name);
  try {
    // Not YAML::LoadAll: Debian's yaml-cpp 0.7 loops there forever, allocating, on text whose
    // first token is a flow entry (a file that is just ","; upstream issue 1040). Load takes the
    // first document; a bounded second pass only looks for a second one.
    const std::string text(yaml);
    const YAML::Node first = YAML::Load(text);
    impl_->parsed = true;
    if (const std::optional<YAML::Mark> second = second_document(text)) {
      impl_->error(ConfigErrorKind::kSyntax, "", "expected one YAML document, found more",
                   to_source_mark(*second));
    }
    impl_->root = first;
  } catch (const YAML::DeepRecursion& e) {
    // yaml-cpp's own message for it is "bad file".
    impl_->error(ConfigErrorKind::kSyntax, "",
                 fmt::format("YAML nested {} levels deep, more than the parser allows", e.depth()),
                 to_source_mark(e.mark));
  } catch (const YAML::Exception& e) {
    impl_->error(ConfigErrorKind::kSyntax, "", "YAML syntax error: " + e.msg,
                 to_source_mark(e.mark));
  }
}

YamlReader::~YamlReader() = default;

bool YamlReader::begin_root() {
  if (!impl_->parsed) return false;
  const YAML::Node& root = impl_->root;
  if (root.IsDefined() && !root.IsNull() && !root.IsMap()) {
    impl_->error(ConfigErrorKind::kWrongType, "",
                 "the top level must be a mapping of keys, got " + describe(root),
                 to_source_mark(root.Mark()));
    return false;
  }
  // An empty document is an empty map: every required key is then reported missing.
  impl_->loaded = true;
  impl_->push_frame(root.IsMap() ? root : YAML::Node(YAML::NodeType::Undefined));
  return true;
}

void YamlReader::end_root() {
  impl_->pop_frame();
}

bool YamlReader::visit_field(const FieldSpec& spec, ParamValue& value) {
  Impl& m = *impl_;
  const SourceMark parent_mark = m.frames.back().mark;
  const auto found = m.find(spec.key);
  m.path.push_key(spec.key);
  bool ok = false;
  if (!found) {
    if (spec.rule.required) {
      m.error_here(ConfigErrorKind::kMissingRequired, "required key missing", parent_mark);
    }
  } else {
    m.mark_present(found->first);
    const YAML::Node& v = found->second;
    const SourceMark mark =
        v.IsNull() ? to_source_mark(found->first.Mark()) : to_source_mark(v.Mark());
    ok = m.read(spec, v, mark, value);
  }
  m.path.pop();
  return ok;
}

bool YamlReader::begin_section(std::string_view key, std::string_view /*description*/) {
  Impl& m = *impl_;
  const auto found = m.find(key);
  if (!found) return false;
  m.path.push_key(key);
  if (m.enter_map(found->first, found->second)) return true;
  m.path.pop();
  return false;
}

bool YamlReader::begin_optional_section(std::string_view key, std::string_view /*description*/,
                                        bool /*has_value*/) {
  Impl& m = *impl_;
  const auto found = m.find(key);
  if (!found) return false;
  m.path.push_key(key);
  if (found->second.IsNull()) {
    // "simulation:" with nothing still means "present, with defaults".
    m.mark_present(found->first);
    m.push_frame(YAML::Node(YAML::NodeType::Undefined));
    return true;
  }
  if (m.enter_map(found->first, found->second)) return true;
  m.path.pop();
  return false;
}

void YamlReader::end_section() {
  impl_->pop_frame();
  impl_->path.pop();
}

std::optional<std::size_t> YamlReader::begin_list(std::string_view key, const ListRule& rule,
                                                  std::string_view /*description*/,
                                                  std::size_t /*current_size*/) {
  Impl& m = *impl_;
  const SourceMark parent_mark = m.frames.back().mark;
  const auto found = m.find(key);
  m.path.push_key(key);
  const auto size_text = [&rule] {
    return rule.max_size == std::numeric_limits<std::size_t>::max()
               ? fmt::format("at least {}", rule.min_size)
               : fmt::format("{} to {}", rule.min_size, rule.max_size);
  };
  if (!found) {
    if (rule.required) {
      m.error_here(ConfigErrorKind::kMissingRequired,
                   fmt::format("required key missing (a list of {} entries)", size_text()),
                   parent_mark);
    }
    m.path.pop();
    return std::nullopt;
  }
  m.mark_present(found->first);
  const YAML::Node& v = found->second;
  if (v.IsNull() || !v.IsSequence()) {
    if (v.IsNull()) {
      if (rule.min_size > 0) {
        m.error_here(ConfigErrorKind::kOutOfRange,
                     fmt::format("must have {} entries, got none", size_text()),
                     to_source_mark(found->first.Mark()));
      }
    } else {
      m.error_here(ConfigErrorKind::kWrongType, "expected a list, got " + describe(v),
                   to_source_mark(v.Mark()));
    }
    m.path.pop();
    return std::nullopt;
  }
  if (v.size() < rule.min_size || v.size() > rule.max_size) {
    m.error_here(ConfigErrorKind::kOutOfRange,
                 fmt::format("must have {} entries, got {}", size_text(), v.size()),
                 to_source_mark(v.Mark()));
  }
  m.lists.push_back(v);
  return v.size();
}

bool YamlReader::begin_element(std::size_t index) {
  Impl& m = *impl_;
  m.path.push_index(index);
  const YAML::Node element = m.lists.back()[index];
  m.marks.emplace(m.path.path(), to_source_mark(element.Mark()));
  if (!element.IsMap()) {
    m.error_here(ConfigErrorKind::kWrongType,
                 "expected a mapping of keys, got " + describe(element),
                 to_source_mark(element.Mark()));
    m.path.pop();
    return false;
  }
  m.push_frame(element);
  return true;
}

void YamlReader::end_element() {
  impl_->pop_frame();
  impl_->path.pop();
}

void YamlReader::end_list() {
  impl_->lists.pop_back();
  impl_->path.pop();
}

bool YamlReader::begin_variant_block(std::string_view block_key, std::string_view tag_key,
                                     std::string_view active_name, BlockState state) {
  Impl& m = *impl_;
  const auto found = m.find(block_key);
  if (!found) return false;
  m.path.push_key(block_key);
  switch (state) {
    case BlockState::kTagUnknown:
      m.mark_present(found->first);
      break;
    case BlockState::kInactive:
      m.mark_present(found->first);
      m.error_here(ConfigErrorKind::kNotAllowed,
                   fmt::format("block allowed only when {} is '{}' (here {} is '{}')", tag_key,
                               block_key, tag_key, active_name),
                   to_source_mark(found->first.Mark()));
      break;
    case BlockState::kActive:
      if (m.enter_map(found->first, found->second)) return true;
      break;
  }
  m.path.pop();
  return false;
}

void YamlReader::add_error(ConfigErrorKind kind, std::string path, std::string message) {
  const SourceMark mark = mark_of(path).value_or(SourceMark{});
  impl_->error(kind, std::move(path), std::move(message), mark);
}

const std::vector<ConfigError>& YamlReader::errors() const {
  return impl_->errors;
}
bool YamlReader::loaded() const {
  return impl_->loaded;
}

std::optional<SourceMark> YamlReader::mark_of(std::string_view path) const {
  // The path itself, else its nearest present parent.
  std::string_view p = path;
  while (!p.empty()) {
    if (const auto it = impl_->marks.find(p); it != impl_->marks.end()) return it->second;
    const auto cut = p.find_last_of(".[");
    if (cut == std::string_view::npos) break;
    p = p.substr(0, cut);
  }
  return std::nullopt;
}

bool YamlReader::has_key(std::string_view path) const {
  return impl_->marks.find(path) != impl_->marks.end();
}

std::vector<std::string> YamlReader::present_keys() const {
  return {impl_->present.begin(), impl_->present.end()};
}

// -----------------------------------------------------------------------------------------------
// YamlWriter

struct YamlWriter::Impl {
  YAML::Emitter out;
};

YamlWriter::YamlWriter() : impl_(std::make_unique<Impl>()) {}
YamlWriter::~YamlWriter() = default;

void YamlWriter::begin_document() {
  impl_->out << YAML::BeginMap;
}

std::string YamlWriter::end_document() {
  impl_->out << YAML::EndMap;
  return std::string(impl_->out.c_str()) + "\n";
}

bool YamlWriter::visit_field(const FieldSpec& spec, ParamValue& value) {
  YAML::Emitter& out = impl_->out;
  out << YAML::Key << std::string(spec.key) << YAML::Value;
  std::visit(Overloaded{
                 [&](bool b) { out << (b ? "true" : "false"); },
                 [&](std::int64_t v) { out << std::to_string(v); },
                 [&](std::uint64_t v) { out << std::to_string(v); },
                 [&](double v) { out << format_number(v); },
                 [&](const std::string& s) { out << YAML::DoubleQuoted << s; },
                 [&](const std::filesystem::path& p) { out << YAML::DoubleQuoted << p.string(); },
                 [&](const std::vector<std::int64_t>& list) {
                   out << YAML::Flow << YAML::BeginSeq;
                   for (const std::int64_t v : list) out << std::to_string(v);
                   out << YAML::EndSeq;
                 },
                 [&](const EnumChoice& e) { out << std::string(e.names[e.index]); },
             },
             value);
  return true;
}

bool YamlWriter::begin_section(std::string_view key, std::string_view /*description*/) {
  impl_->out << YAML::Key << std::string(key) << YAML::Value << YAML::BeginMap;
  return true;
}

bool YamlWriter::begin_optional_section(std::string_view key, std::string_view description,
                                        bool has_value) {
  return has_value && begin_section(key, description);
}

void YamlWriter::end_section() {
  impl_->out << YAML::EndMap;
}

std::optional<std::size_t> YamlWriter::begin_list(std::string_view key, const ListRule& /*rule*/,
                                                  std::string_view /*description*/,
                                                  std::size_t current_size) {
  impl_->out << YAML::Key << std::string(key) << YAML::Value << YAML::BeginSeq;
  return current_size;
}

bool YamlWriter::begin_element(std::size_t /*index*/) {
  impl_->out << YAML::BeginMap;
  return true;
}

void YamlWriter::end_element() {
  impl_->out << YAML::EndMap;
}
void YamlWriter::end_list() {
  impl_->out << YAML::EndSeq;
}

bool YamlWriter::begin_variant_block(std::string_view block_key, std::string_view /*tag_key*/,
                                     std::string_view /*active_name*/, BlockState state) {
  if (state != BlockState::kActive) return false;
  return begin_section(block_key, {});
}

// -----------------------------------------------------------------------------------------------
// SchemaCollector

struct SchemaCollector::Impl {
  KeyPath path;
  std::vector<std::string> notes;  ///< per open section: a condition its keys inherit
  std::vector<SchemaRow> rows;

  std::string note() const {
    for (auto it = notes.rbegin(); it != notes.rend(); ++it) {
      if (!it->empty()) return *it;
    }
    return {};
  }
  std::string described(std::string_view description) const {
    const std::string n = note();
    if (n.empty()) return std::string(description);
    return fmt::format("{} ({})", description, n);
  }
};

SchemaCollector::SchemaCollector() : impl_(std::make_unique<Impl>()) {}
SchemaCollector::~SchemaCollector() = default;

std::vector<SchemaRow> SchemaCollector::take_rows() {
  return std::move(impl_->rows);
}

bool SchemaCollector::visit_field(const FieldSpec& spec, ParamValue& value) {
  Impl& m = *impl_;
  m.path.push_key(spec.key);
  SchemaRow row;
  row.key = m.path.normal();
  row.type = std::string(spec.type_name);
  row.default_value = spec.rule.required ? "required" : format_value(value);
  std::vector<std::string> allowed;
  if (const auto* e = std::get_if<EnumChoice>(&value)) {
    allowed.push_back(join(e->names, ", "));
    if (spec.rule.required) row.default_value = "required";
  }
  const std::string range = bounds_text(spec.bounds, unit_of(spec.description));
  if (!range.empty()) {
    allowed.push_back(std::holds_alternative<std::vector<std::int64_t>>(value) ? "each " + range
                                                                               : range);
  }
  if (spec.rule.format != nullptr) {
    allowed.push_back(fmt::format("matches {}", spec.rule.format->description));
  }
  if (spec.rule.check != nullptr) allowed.emplace_back(spec.rule.check->description);
  if (std::holds_alternative<std::filesystem::path>(value)) {
    allowed.emplace_back("existing file, or empty");
  }
  row.allowed = fmt::format("{}", fmt::join(allowed, "; "));
  row.description = m.described(spec.description);
  m.rows.push_back(std::move(row));
  m.path.pop();
  return true;
}

bool SchemaCollector::begin_section(std::string_view key, std::string_view description) {
  Impl& m = *impl_;
  m.path.push_key(key);
  if (!description.empty()) {
    m.rows.push_back(SchemaRow{m.path.normal(), "section", "", "", m.described(description)});
  }
  m.notes.emplace_back();
  return true;
}

bool SchemaCollector::begin_optional_section(std::string_view key, std::string_view description,
                                             bool /*has_value*/) {
  Impl& m = *impl_;
  m.path.push_key(key);
  m.rows.push_back(SchemaRow{m.path.normal(), "section", "absent", "", m.described(description)});
  m.notes.emplace_back();
  return true;
}

void SchemaCollector::end_section() {
  impl_->notes.pop_back();
  impl_->path.pop();
}

std::optional<std::size_t> SchemaCollector::begin_list(std::string_view key, const ListRule& rule,
                                                       std::string_view description,
                                                       std::size_t /*current_size*/) {
  Impl& m = *impl_;
  m.path.push_key(key);
  const std::string size = rule.max_size == std::numeric_limits<std::size_t>::max()
                               ? fmt::format("at least {} entries", rule.min_size)
                               : fmt::format("{} to {} entries", rule.min_size, rule.max_size);
  m.rows.push_back(SchemaRow{m.path.normal(), "list", rule.required ? "required" : "[]", size,
                             m.described(description)});
  return 1;
}

bool SchemaCollector::begin_element(std::size_t index) {
  impl_->path.push_index(index);
  return true;
}

void SchemaCollector::end_element() {
  impl_->path.pop();
}
void SchemaCollector::end_list() {
  impl_->path.pop();
}

bool SchemaCollector::begin_variant_block(std::string_view block_key, std::string_view tag_key,
                                          std::string_view /*active_name*/, BlockState /*state*/) {
  Impl& m = *impl_;
  m.path.push_key(block_key);
  m.notes.push_back(fmt::format("only when {} is {}", tag_key, block_key));
  m.rows.push_back(
      SchemaRow{m.path.normal(), "section", "", "",
                fmt::format("settings of type {}", block_key) + " (" + m.notes.back() + ")"});
  return true;
}

}  // namespace safetrack::daemon
