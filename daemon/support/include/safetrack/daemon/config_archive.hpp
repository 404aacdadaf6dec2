#pragma once
// Archives that visit Params structs through their `serialize(Archive&)` member (the pattern of
// core/param_archive.hpp) to load them from YAML with full validation (YamlReader), to write the
// effective values back as YAML (YamlWriter), and to list every parameter with its type, default,
// bounds and description (SchemaCollector).
//
// What a serialize() member may call on an archive:
//
//   a("key", field, Bounds{...}, "description [unit]");            // core's four-argument form
//   a("key", field, Bounds{...}, "description", FieldRule{...});    // + required / format / check
//   a.nested("key", sub_params);                                    // a sub-map, always present
//   a.optional_nested("key", std::optional<Sub>&, "description");   // a sub-map that may be absent
//   a.list("key", std::vector<Item>&, ListRule{...}, "description"); // a list of sub-maps
//   a.tagged_variant("type", std::variant<A, B>&, "description", FieldRule{});
//       // "type: a" selects alternative A (A::kTypeName == "a") and its settings come from the
//       // sibling block "a:"; a block named after another alternative is an error.
//
// Field types: bool, any integer type, float, double, std::string, std::filesystem::path (a file
// that must exist when set; relative paths resolve against the config file's directory),
// std::vector of an integer type, and enums that have an `enum_names(E)` function found by
// argument-dependent lookup returning a std::array of std::pair<E, std::string_view>.
#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <variant>
#include <vector>

#include "safetrack/core/param_archive.hpp"

namespace safetrack::daemon {

/// A textual format a string parameter must match, e.g. a name pattern.
struct StringFormat {
  std::string_view description;  ///< shown in errors and the schema, e.g. "[a-z0-9_]{1,31}"
  bool (*matches)(std::string_view value){nullptr};
};

/// An extra check on a numeric parameter beyond its Bounds, e.g. "a power of two".
struct NumberCheck {
  std::string_view description;  ///< shown as "must be <description>"
  bool (*holds)(double value){nullptr};
};

/// Extra rules of one field. Fields are optional (keep their default) unless `required`.
struct FieldRule {
  bool required{false};
  const StringFormat* format{nullptr};
  const NumberCheck* check{nullptr};
};

/// Rules of a list of sub-maps.
struct ListRule {
  std::size_t min_size{0};
  std::size_t max_size{std::numeric_limits<std::size_t>::max()};
  bool required{false};
};

/// Where an archive reads from or writes to.
enum class ArchiveDirection { kLoad, kSave, kDescribe };

/// Enums usable as parameters: `enum_names(E{})` is found by ADL and returns an array of
/// (value, name) pairs.
template <typename E>
concept NamedEnum = std::is_enum_v<E> && requires(E e) {
  { enum_names(e).size() } -> std::convertible_to<std::size_t>;
  { enum_names(e)[0].second } -> std::convertible_to<std::string_view>;
};

namespace detail {

template <typename E>
constexpr auto make_enum_name_list() {
  constexpr auto pairs = enum_names(E{});
  std::array<std::string_view, pairs.size()> names{};
  for (std::size_t i = 0; i < pairs.size(); ++i) names[i] = pairs[i].second;
  return names;
}
template <typename E>
inline constexpr auto kEnumNameList = make_enum_name_list<E>();

template <typename T>
inline constexpr bool kIsIntList = false;
template <typename I>
inline constexpr bool kIsIntList<std::vector<I>> =
    std::is_integral_v<I> && !std::is_same_v<I, bool>;

template <typename T>
struct ValueTypeOf {
  using type = T;
};
template <typename I>
struct ValueTypeOf<std::vector<I>> {
  using type = I;
};

}  // namespace detail

/// Name of an enum value, or "?" for a value without a name.
template <NamedEnum E>
constexpr std::string_view enum_name(E value) {
  for (const auto& [v, name] : enum_names(value)) {
    if (v == value) return name;
  }
  return "?";
}

/// Enum value of a name, if the name is one of the enum's names.
template <NamedEnum E>
constexpr std::optional<E> enum_from_name(std::string_view name) {
  for (const auto& [v, n] : enum_names(E{})) {
    if (n == name) return v;
  }
  return std::nullopt;
}

/// A value of one of the supported field kinds, in a type-erased form the archives work on.
struct EnumChoice {
  std::size_t index{0};
  std::span<const std::string_view> names;
};
using ParamValue = std::variant<bool, std::int64_t, std::uint64_t, double, std::string,
                                std::filesystem::path, std::vector<std::int64_t>, EnumChoice>;

/// Everything an archive knows about one field besides its value.
struct FieldSpec {
  std::string_view key;
  std::string_view description;
  Bounds bounds;  ///< for integers: already narrowed to the range of the C++ type
  FieldRule rule;
  std::string_view type_name;  ///< as shown in the schema: "float", "int", "uint", ...
};

/// Whether a variant block belongs to the alternative the tag selected.
enum class BlockState { kActive, kInactive, kTagUnknown };

/// Base of all archives: the templated visiting front end that serialize() members call, on top
/// of a small set of virtual hooks that each archive implements.
class ParamArchive {
 public:
  virtual ~ParamArchive() = default;
  ParamArchive(const ParamArchive&) = delete;
  ParamArchive& operator=(const ParamArchive&) = delete;

  virtual ArchiveDirection direction() const = 0;

  /// Visits one field (the core four-argument form, plus an optional rule).
  template <typename T>
  void operator()(std::string_view key, T& field, const Bounds& bounds,
                  std::string_view description, const FieldRule& rule = {}) {
    ParamValue value = to_value(field);
    const FieldSpec spec{key, description, narrowed_bounds<T>(bounds), rule, type_name_of<T>()};
    visit_field(spec, value);
    if (direction() == ArchiveDirection::kLoad) from_value(value, field);
  }

  /// Visits a sub-map whose keys are the fields of `sub`.
  template <typename Sub>
  void nested(std::string_view key, Sub& sub, std::string_view description = {}) {
    if (begin_section(key, description)) {
      sub.serialize(*this);
      end_section();
    }
  }

  /// Visits a sub-map that may be absent; loading sets `sub` only when the key is present.
  template <typename Sub>
  void optional_nested(std::string_view key, std::optional<Sub>& sub,
                       std::string_view description) {
    if (!begin_optional_section(key, description, sub.has_value())) return;
    switch (direction()) {
      case ArchiveDirection::kLoad:
        sub.emplace();
        sub->serialize(*this);
        break;
      case ArchiveDirection::kSave:
        sub->serialize(*this);
        break;
      case ArchiveDirection::kDescribe: {
        Sub scratch{};
        scratch.serialize(*this);
        break;
      }
    }
    end_section();
  }

  /// Visits a list of sub-maps.
  template <typename Item>
  void list(std::string_view key, std::vector<Item>& items, const ListRule& rule,
            std::string_view description) {
    const std::optional<std::size_t> count = begin_list(key, rule, description, items.size());
    if (!count) return;
    switch (direction()) {
      case ArchiveDirection::kLoad:
        items.assign(*count, Item{});
        for (std::size_t i = 0; i < *count; ++i) visit_element(i, items[i]);
        break;
      case ArchiveDirection::kSave:
        for (std::size_t i = 0; i < items.size(); ++i) visit_element(i, items[i]);
        break;
      case ArchiveDirection::kDescribe: {
        Item scratch{};
        visit_element(0, scratch);
        break;
      }
    }
    end_list();
  }

  /// Visits a tag field selecting one alternative of `v`, then the block of that alternative.
  /// Each alternative has `static constexpr std::string_view kTypeName` and serialize().
  template <typename... Alts>
  void tagged_variant(std::string_view tag_key, std::variant<Alts...>& v,
                      std::string_view description, const FieldRule& rule = {}) {
    static constexpr std::array<std::string_view, sizeof...(Alts)> kNames{Alts::kTypeName...};
    ParamValue tag = EnumChoice{v.index(), kNames};
    const FieldSpec spec{tag_key, description, kAny, rule, "enum"};
    const bool tag_known = visit_field(spec, tag);
    const std::size_t active = std::get<EnumChoice>(tag).index;
    if (direction() == ArchiveDirection::kLoad && tag_known) emplace_alternative(v, active);
    visit_blocks(tag_key, v, tag_known ? std::optional<std::size_t>{active} : std::nullopt,
                 std::index_sequence_for<Alts...>{});
  }

 protected:
  ParamArchive() = default;

  /// Reads, writes or describes one value. Loading overwrites `value` (same alternative) when
  /// the key is present and valid. Returns false when loading found the key absent or invalid.
  virtual bool visit_field(const FieldSpec& spec, ParamValue& value) = 0;
  /// Returns whether to visit the section's fields.
  virtual bool begin_section(std::string_view key, std::string_view description) = 0;
  virtual bool begin_optional_section(std::string_view key, std::string_view description,
                                      bool has_value) = 0;
  virtual void end_section() = 0;
  /// Returns the number of elements to visit, or nothing to skip the list.
  virtual std::optional<std::size_t> begin_list(std::string_view key, const ListRule& rule,
                                                std::string_view description,
                                                std::size_t current_size) = 0;
  /// Returns whether to visit element `index`.
  virtual bool begin_element(std::size_t index) = 0;
  virtual void end_element() = 0;
  virtual void end_list() = 0;
  /// Returns whether to visit the block `block_key` of a tagged variant.
  virtual bool begin_variant_block(std::string_view block_key, std::string_view tag_key,
                                   std::string_view active_name, BlockState state) = 0;

 private:
  template <typename T>
  static ParamValue to_value(const T& field) {
    if constexpr (std::is_same_v<T, bool>) {
      return field;
    } else if constexpr (std::is_enum_v<T>) {
      static_assert(NamedEnum<T>, "enum parameters need an enum_names(E) function found by ADL");
      constexpr auto pairs = enum_names(T{});
      std::size_t index = 0;
      for (std::size_t i = 0; i < pairs.size(); ++i) {
        if (pairs[i].first == field) index = i;
      }
      return EnumChoice{index, detail::kEnumNameList<T>};
    } else if constexpr (std::is_integral_v<T> && std::is_signed_v<T>) {
      return static_cast<std::int64_t>(field);
    } else if constexpr (std::is_integral_v<T>) {
      return static_cast<std::uint64_t>(field);
    } else if constexpr (std::is_floating_point_v<T>) {
      return static_cast<double>(field);
    } else if constexpr (std::is_same_v<T, std::string>) {
      return field;
    } else if constexpr (std::is_same_v<T, std::filesystem::path>) {
      return field;
    } else if constexpr (detail::kIsIntList<T>) {
      return std::vector<std::int64_t>(field.begin(), field.end());
    } else {
      static_assert(!sizeof(T), "unsupported parameter type");
    }
  }

  template <typename T>
  static void from_value(const ParamValue& value, T& field) {
    if constexpr (std::is_same_v<T, bool>) {
      field = std::get<bool>(value);
    } else if constexpr (std::is_enum_v<T>) {
      field = enum_names(T{})[std::get<EnumChoice>(value).index].first;
    } else if constexpr (std::is_integral_v<T> && std::is_signed_v<T>) {
      field = static_cast<T>(std::get<std::int64_t>(value));
    } else if constexpr (std::is_integral_v<T>) {
      field = static_cast<T>(std::get<std::uint64_t>(value));
    } else if constexpr (std::is_floating_point_v<T>) {
      field = static_cast<T>(std::get<double>(value));
    } else if constexpr (std::is_same_v<T, std::string> ||
                         std::is_same_v<T, std::filesystem::path>) {
      field = std::get<T>(value);
    } else if constexpr (detail::kIsIntList<T>) {
      const auto& list = std::get<std::vector<std::int64_t>>(value);
      field.assign(list.size(), {});
      for (std::size_t i = 0; i < list.size(); ++i) {
        field[i] = static_cast<typename T::value_type>(list[i]);
      }
    }
  }

  /// Integer bounds are narrowed to what the C++ type can hold (when that is exact in a double).
  template <typename T>
  static Bounds narrowed_bounds(Bounds b) {
    using Elem =
        std::conditional_t<detail::kIsIntList<T>, typename detail::ValueTypeOf<T>::type, T>;
    if constexpr (std::is_integral_v<Elem> && !std::is_same_v<Elem, bool>) {
      if constexpr (sizeof(Elem) <= 4) {
        const double lo = static_cast<double>(std::numeric_limits<Elem>::min());
        const double hi = static_cast<double>(std::numeric_limits<Elem>::max());
        if (b.min < lo) {
          b.min = lo;
          b.open &= ~Bounds::kOpenMin;
        }
        if (b.max > hi) {
          b.max = hi;
          b.open &= ~Bounds::kOpenMax;
        }
      } else if constexpr (std::is_unsigned_v<Elem>) {
        if (b.min < 0.0) {
          b.min = 0.0;
          b.open &= ~Bounds::kOpenMin;
        }
      }
    }
    return b;
  }
  template <typename T>
  static constexpr std::string_view type_name_of() {
    if constexpr (std::is_same_v<T, bool>)
      return "bool";
    else if constexpr (std::is_enum_v<T>)
      return "enum";
    else if constexpr (std::is_integral_v<T> && std::is_signed_v<T>)
      return "int";
    else if constexpr (std::is_integral_v<T>)
      return "uint";
    else if constexpr (std::is_floating_point_v<T>)
      return "float";
    else if constexpr (std::is_same_v<T, std::string>)
      return "string";
    else if constexpr (std::is_same_v<T, std::filesystem::path>)
      return "path";
    else if constexpr (detail::kIsIntList<T>)
      return "list of int";
    else
      return "?";
  }

  template <typename Item>
  void visit_element(std::size_t index, Item& item) {
    if (begin_element(index)) {
      item.serialize(*this);
      end_element();
    }
  }

  template <typename... Alts, std::size_t... Is>
  static void emplace_alternative(std::variant<Alts...>& v, std::size_t index,
                                  std::index_sequence<Is...> /*unused*/) {
    (void)((index == Is ? (v.template emplace<Is>(), true) : false) || ...);
  }
  template <typename... Alts>
  static void emplace_alternative(std::variant<Alts...>& v, std::size_t index) {
    if (v.index() != index) emplace_alternative(v, index, std::index_sequence_for<Alts...>{});
  }

  template <typename... Alts, std::size_t... Is>
  void visit_blocks(std::string_view tag_key, std::variant<Alts...>& v,
                    std::optional<std::size_t> active, std::index_sequence<Is...> /*unused*/) {
    static constexpr std::array<std::string_view, sizeof...(Alts)> kNames{Alts::kTypeName...};
    const std::string_view active_name = active ? kNames[*active] : std::string_view{};
    (visit_block<Is>(tag_key, v, active, active_name), ...);
  }

  template <std::size_t I, typename... Alts>
  void visit_block(std::string_view tag_key, std::variant<Alts...>& v,
                   std::optional<std::size_t> active, std::string_view active_name) {
    using Alt = std::variant_alternative_t<I, std::variant<Alts...>>;
    const BlockState state = !active ? BlockState::kTagUnknown
                                     : (*active == I ? BlockState::kActive : BlockState::kInactive);
    if (!begin_variant_block(Alt::kTypeName, tag_key, active_name, state)) return;
    if (state == BlockState::kActive && direction() != ArchiveDirection::kDescribe) {
      std::get<I>(v).serialize(*this);
    } else {
      Alt scratch{};
      scratch.serialize(*this);
    }
    end_section();
  }
};

/// Where in the YAML text a key or value is; 1-based, 0 = unknown.
struct SourceMark {
  int line{0};
  int column{0};
};

/// Kinds of problems the reader finds; each has its own wording.
enum class ConfigErrorKind {
  kFileNotFound,     ///< the config file or a file it names does not exist
  kCannotRead,       ///< the file exists but cannot be read, or is not a regular file
  kSyntax,           ///< YAML syntax error
  kUnknownKey,       ///< a key no parameter has
  kDuplicateKey,     ///< a key given twice in one map
  kWrongType,        ///< e.g. a string where a number belongs
  kOutOfRange,       ///< a number outside its bounds or a list of the wrong length
  kBadFormat,        ///< a string not matching its format, an enum name not in the list
  kMissingRequired,  ///< a required key is absent
  kNotAllowed,       ///< a key present where it must not be (e.g. a block for another type)
  kDuplicateName,    ///< two sensors with the same name
  kInconsistent,     ///< values that are valid alone but contradict each other
  kUnsafe,           ///< a setting refused on a robot (unless safety.unsafe_for_robot_use)
};

std::string_view to_string(ConfigErrorKind kind);

/// One problem found in a config: where it is and why it is wrong.
struct ConfigError {
  ConfigErrorKind kind{ConfigErrorKind::kSyntax};
  std::string path;     ///< key path, e.g. "sensors[1].rate_hz"; empty for whole-file errors
  std::string message;  ///< the reason, e.g. "must be in (0, 100] Hz, got -5"
  std::string file;     ///< config file name, when loaded from a file
  SourceMark mark;      ///< position of the key or value in the file, when known

  /// "file:line:column: path: message", leaving out what is unknown.
  std::string to_string() const;
};

/// Loads a YAML mapping into Params structs, collecting every problem instead of stopping at the
/// first: unknown keys (with a suggestion), duplicate keys, wrong types, out-of-range values,
/// missing required keys, files that do not exist.
class YamlReader final : public ParamArchive {
 public:
  /// Parses `yaml`; a syntax error is recorded as the first error and leaves nothing to visit.
  YamlReader(std::string_view yaml, std::filesystem::path base_dir, std::string file_name = {});
  ~YamlReader() override;

  /// Visits the top-level map with `params.serialize(*this)` and checks it for unknown keys.
  template <typename Params>
  void load(Params& params) {
    if (begin_root()) {
      params.serialize(*this);
      end_root();
    }
  }

  /// Records a problem found after loading (e.g. a cross-field check), with the mark of `path`.
  void add_error(ConfigErrorKind kind, std::string path, std::string message);
  const std::vector<ConfigError>& errors() const;
  /// True when load() could visit the document: valid YAML whose top level is a mapping (or
  /// empty). Cross-field checks make sense only then.
  bool loaded() const;
  /// Position of a key path that was present, e.g. "sensors[0].name".
  std::optional<SourceMark> mark_of(std::string_view path) const;
  /// Key paths present in the YAML, with list indices written as "[]", sorted.
  std::vector<std::string> present_keys() const;
  /// Whether the file gives exactly this key path (e.g. "safety.decision.intrusion_distance_m"),
  /// as opposed to leaving it at its default.
  bool has_key(std::string_view path) const;

  ArchiveDirection direction() const override { return ArchiveDirection::kLoad; }

 protected:
  bool visit_field(const FieldSpec& spec, ParamValue& value) override;
  bool begin_section(std::string_view key, std::string_view description) override;
  bool begin_optional_section(std::string_view key, std::string_view description,
                              bool has_value) override;
  void end_section() override;
  std::optional<std::size_t> begin_list(std::string_view key, const ListRule& rule,
                                        std::string_view description,
                                        std::size_t current_size) override;
  bool begin_element(std::size_t index) override;
  void end_element() override;
  void end_list() override;
  bool begin_variant_block(std::string_view block_key, std::string_view tag_key,
                           std::string_view active_name, BlockState state) override;

 private:
  bool begin_root();
  void end_root();

  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Writes the visited values as a YAML document (strings quoted, lists of numbers inline).
class YamlWriter final : public ParamArchive {
 public:
  YamlWriter();
  ~YamlWriter() override;

  template <typename Params>
  static std::string write(const Params& params) {
    Params copy = params;  // serialize() is not const
    YamlWriter writer;
    writer.begin_document();
    copy.serialize(writer);
    return writer.end_document();
  }

  ArchiveDirection direction() const override { return ArchiveDirection::kSave; }

 protected:
  bool visit_field(const FieldSpec& spec, ParamValue& value) override;
  bool begin_section(std::string_view key, std::string_view description) override;
  bool begin_optional_section(std::string_view key, std::string_view description,
                              bool has_value) override;
  void end_section() override;
  std::optional<std::size_t> begin_list(std::string_view key, const ListRule& rule,
                                        std::string_view description,
                                        std::size_t current_size) override;
  bool begin_element(std::size_t index) override;
  void end_element() override;
  void end_list() override;
  bool begin_variant_block(std::string_view block_key, std::string_view tag_key,
                           std::string_view active_name, BlockState state) override;

 private:
  void begin_document();
  std::string end_document();

  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// One row of the parameter table.
struct SchemaRow {
  std::string key;            ///< e.g. "sensors[].sim_lidar.fov_deg"
  std::string type;           ///< bool, int, uint, float, string, path, enum, list of int, ...
  std::string default_value;  ///< as YAML; "required" for required keys
  std::string allowed;        ///< bounds, enum names, format, extra checks
  std::string description;
};

/// Collects the parameter table of default-constructed Params.
class SchemaCollector final : public ParamArchive {
 public:
  SchemaCollector();
  ~SchemaCollector() override;

  template <typename Params>
  static std::vector<SchemaRow> collect() {
    Params defaults{};
    SchemaCollector collector;
    defaults.serialize(collector);
    return collector.take_rows();
  }

  ArchiveDirection direction() const override { return ArchiveDirection::kDescribe; }

 protected:
  bool visit_field(const FieldSpec& spec, ParamValue& value) override;
  bool begin_section(std::string_view key, std::string_view description) override;
  bool begin_optional_section(std::string_view key, std::string_view description,
                              bool has_value) override;
  void end_section() override;
  std::optional<std::size_t> begin_list(std::string_view key, const ListRule& rule,
                                        std::string_view description,
                                        std::size_t current_size) override;
  bool begin_element(std::size_t index) override;
  void end_element() override;
  void end_list() override;
  bool begin_variant_block(std::string_view block_key, std::string_view tag_key,
                           std::string_view active_name, BlockState state) override;

 private:
  std::vector<SchemaRow> take_rows();

  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// "must be in (0, 100] Hz" style text of a Bounds; `unit` may be empty. Empty for no bounds.
std::string bounds_text(const Bounds& bounds, std::string_view unit);
/// The unit of a description ending in "[unit]", e.g. "Hz"; empty when there is none.
std::string_view unit_of(std::string_view description);
/// Shortest text that reads back as the same double ("0.1", "20", "1e-06").
std::string format_number(double value);
/// The candidate closest to `word` by edit distance, if close enough to be a likely typo.
std::optional<std::string_view> closest_match(std::string_view word,
                                              std::span<const std::string_view> candidates);

}  // namespace safetrack::daemon
