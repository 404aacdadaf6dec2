// Tests of the archives themselves (config_archive.hpp) on small Params structs of their own,
// and on a core Params struct, independent of the daemon's schema.
#include "safetrack/daemon/config_archive.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include "safetrack/core/fusion_grid.hpp"

namespace safetrack::daemon {
namespace {

namespace fs = std::filesystem;

enum class Colour { kRed, kGreen };
constexpr auto enum_names(Colour /*unused*/) {
  using P = std::pair<Colour, std::string_view>;
  return std::array{P{Colour::kRed, "red"}, P{Colour::kGreen, "green"}};
}

struct Alpha {
  static constexpr std::string_view kTypeName = "alpha";
  int a{1};
  template <typename A>
  void serialize(A& ar) {
    ar("a", a, Bounds{0, 10}, "alpha setting");
  }
};
struct Beta {
  static constexpr std::string_view kTypeName = "beta";
  double b{2.5};
  template <typename A>
  void serialize(A& ar) {
    ar("b", b, Bounds{0.0, 5.0}, "beta setting [m]");
  }
};

struct Item {
  std::string name;
  std::variant<Alpha, Beta> kind;
  template <typename A>
  void serialize(A& ar) {
    ar("name", name, kAny, "item name", FieldRule{.required = true});
    ar.tagged_variant("type", kind, "item type", FieldRule{.required = true});
  }
};

struct Extra {
  bool on{false};
  template <typename A>
  void serialize(A& ar) {
    ar("on", on, kAny, "switch");
  }
};

struct Root {
  std::uint8_t small{7};
  float ratio{0.5F};
  Colour colour{Colour::kGreen};
  std::vector<std::uint16_t> ports;
  std::vector<Item> items;
  std::optional<Extra> extra;
  template <typename A>
  void serialize(A& ar) {
    ar("small", small, kAny, "a small number");
    ar("ratio", ratio, Bounds{0.0, 1.0, Bounds::kOpenMax}, "a ratio");
    ar("colour", colour, kAny, "a colour");
    ar("ports", ports, Bounds{1, 65535}, "ports");
    ar.list("items", items, ListRule{.min_size = 0, .max_size = 3}, "the items");
    ar.optional_nested("extra", extra, "optional extras");
  }
};

struct Loaded {
  Root root;
  std::vector<ConfigError> errors;
};

Loaded read(const std::string& yaml) {
  YamlReader reader(yaml, fs::temp_directory_path(), "t.yaml");
  Loaded out;
  reader.load(out.root);
  out.errors = reader.errors();
  return out;
}

std::string dump(const std::vector<ConfigError>& errors) {
  std::string out;
  for (const ConfigError& e : errors) out += "  " + e.to_string() + "\n";
  return out;
}

// Confirms the tag selects the alternative and its block fills it.
TEST(TaggedVariant, TagSelectsAlternativeAndBlockFillsIt) {
  const Loaded l = read("items:\n  - {name: x, type: beta, beta: {b: 4}}\n");
  ASSERT_TRUE(l.errors.empty()) << dump(l.errors);
  ASSERT_EQ(l.root.items.size(), 1U);
  const auto* beta = std::get_if<Beta>(&l.root.items[0].kind);
  ASSERT_NE(beta, nullptr);
  EXPECT_EQ(beta->b, 4.0);
}

// Confirms a block of another alternative than the tag's is rejected by name.
TEST(TaggedVariant, BlockOfOtherTypeIsNotAllowed) {
  const Loaded l = read("items:\n  - {name: x, type: alpha, beta: {b: 4}}\n");
  ASSERT_EQ(l.errors.size(), 1U) << dump(l.errors);
  EXPECT_EQ(l.errors[0].kind, ConfigErrorKind::kNotAllowed);
  EXPECT_EQ(l.errors[0].path, "items[0].beta");
  EXPECT_EQ(l.errors[0].message, "block allowed only when type is 'beta' (here type is 'alpha')");
}

// Confirms that with a bad tag, only the tag is reported (its blocks are not "unknown keys").
TEST(TaggedVariant, BadTagReportsOnlyTheTag) {
  const Loaded l = read("items:\n  - {name: x, type: gamma, beta: {b: 4}}\n");
  ASSERT_EQ(l.errors.size(), 1U) << dump(l.errors);
  EXPECT_EQ(l.errors[0].path, "items[0].type");
  EXPECT_EQ(l.errors[0].kind, ConfigErrorKind::kBadFormat);
}

// Confirms errors inside the active block carry the block's path.
TEST(TaggedVariant, ErrorInsideBlockHasBlockPath) {
  const Loaded l = read("items:\n  - {name: x, type: alpha, alpha: {a: 11}}\n");
  ASSERT_EQ(l.errors.size(), 1U) << dump(l.errors);
  EXPECT_EQ(l.errors[0].path, "items[0].alpha.a");
  EXPECT_EQ(l.errors[0].message, "must be in [0, 10], got 11");
}

// Confirms integer fields are bounded by their C++ type even without Bounds.
TEST(Fields, IntegerNarrowedToItsType) {
  const Loaded l = read("small: 300\n");
  ASSERT_EQ(l.errors.size(), 1U) << dump(l.errors);
  EXPECT_EQ(l.errors[0].message, "must be in [0, 255], got 300");
  EXPECT_EQ(l.root.small, 7);  // the default stays
}

// Confirms float fields, open bounds, enums and integer lists load.
TEST(Fields, FloatEnumAndListLoad) {
  const Loaded l = read("ratio: 0.25\ncolour: red\nports: [80, 443]\n");
  ASSERT_TRUE(l.errors.empty()) << dump(l.errors);
  EXPECT_EQ(l.root.ratio, 0.25F);
  EXPECT_EQ(l.root.colour, Colour::kRed);
  EXPECT_EQ(l.root.ports, (std::vector<std::uint16_t>{80, 443}));
  const Loaded open = read("ratio: 1\n");
  ASSERT_EQ(open.errors.size(), 1U);
  EXPECT_EQ(open.errors[0].message, "must be in [0, 1), got 1");
}

// Confirms an optional section is absent unless given, and "extra:" alone gives defaults.
TEST(Fields, OptionalSection) {
  EXPECT_FALSE(read("{}").root.extra.has_value());
  const Loaded empty = read("extra:\n");
  ASSERT_TRUE(empty.root.extra.has_value());
  EXPECT_FALSE(empty.root.extra->on);
  EXPECT_TRUE(read("extra: {on: true}\n").root.extra->on);
}

// Confirms a core Params struct is loaded and validated through its own bounds and unit.
TEST(CoreParams, GridParamsValidatedByTheirOwnBounds) {
  YamlReader reader("resolution_m: 5\nsize_m: 12\n", fs::temp_directory_path());
  GridParams grid;
  reader.load(grid);
  ASSERT_EQ(reader.errors().size(), 1U) << dump(reader.errors());
  EXPECT_EQ(reader.errors()[0].path, "resolution_m");
  EXPECT_EQ(reader.errors()[0].message, "must be in [0.01, 1] m, got 5");
  EXPECT_EQ(grid.size_m, 12.0);
  EXPECT_EQ(grid.resolution_m, GridParams{}.resolution_m);
}

// Confirms the writer's output (quoted strings, inline number lists, enum names).
TEST(Writer, WritesEveryField) {
  Root root;
  root.ports = {80};
  root.items.push_back(Item{"x", Beta{}});
  root.extra = Extra{true};
  EXPECT_EQ(YamlWriter::write(root),
            "small: 7\n"
            "ratio: 0.5\n"
            "colour: green\n"
            "ports: [80]\n"
            "items:\n"
            "  - name: \"x\"\n"
            "    type: beta\n"
            "    beta:\n"
            "      b: 2.5\n"
            "extra:\n"
            "  on: true\n");
}

// Confirms the schema lists each parameter with type, default, allowed values and description.
TEST(Schema, RowsDescribeEveryParameter) {
  const std::vector<SchemaRow> rows = SchemaCollector::collect<Root>();
  const auto row = [&rows](const std::string& key) -> const SchemaRow* {
    for (const SchemaRow& r : rows) {
      if (r.key == key) return &r;
    }
    return nullptr;
  };
  ASSERT_NE(row("small"), nullptr);
  EXPECT_EQ(row("small")->type, "uint");
  EXPECT_EQ(row("small")->default_value, "7");
  EXPECT_EQ(row("small")->allowed, "[0, 255]");
  ASSERT_NE(row("colour"), nullptr);
  EXPECT_EQ(row("colour")->allowed, "red, green");
  EXPECT_EQ(row("colour")->default_value, "green");
  ASSERT_NE(row("ports"), nullptr);
  EXPECT_EQ(row("ports")->allowed, "each [1, 65535]");
  ASSERT_NE(row("items"), nullptr);
  EXPECT_EQ(row("items")->allowed, "0 to 3 entries");
  ASSERT_NE(row("items[].name"), nullptr);
  EXPECT_EQ(row("items[].name")->default_value, "required");
  ASSERT_NE(row("items[].type"), nullptr);
  EXPECT_EQ(row("items[].type")->allowed, "alpha, beta");
  ASSERT_NE(row("items[].beta.b"), nullptr);
  EXPECT_EQ(row("items[].beta.b")->allowed, "[0, 5] m");
  EXPECT_EQ(row("items[].beta.b")->description, "beta setting [m] (only when type is beta)");
  ASSERT_NE(row("extra.on"), nullptr);
}

// Confirms the helpers that word the messages.
TEST(Helpers, BoundsTextUnitAndNumbers) {
  EXPECT_EQ(bounds_text(Bounds{0.0, 100.0, Bounds::kOpenMin}, "Hz"), "(0, 100] Hz");
  EXPECT_EQ(bounds_text(Bounds{0.0}, "s"), ">= 0 s");
  EXPECT_EQ(bounds_text(Bounds{0.0, std::numeric_limits<double>::infinity(), Bounds::kOpenMin}, ""),
            "> 0");
  EXPECT_EQ(bounds_text(kAny, "m"), "");
  EXPECT_EQ(unit_of("fusion loop rate [Hz]"), "Hz");
  EXPECT_EQ(unit_of("no unit"), "");
  EXPECT_EQ(format_number(0.1), "0.1");
  EXPECT_EQ(format_number(20.0), "20");
}

// Confirms typo suggestions: near misses match, unrelated words do not.
TEST(Helpers, ClosestMatch) {
  const std::array<std::string_view, 3> keys{"resolution_m", "size_m", "floor_height_m"};
  EXPECT_EQ(closest_match("resolutionm", keys), "resolution_m");
  EXPECT_EQ(closest_match("Size_M", keys), "size_m");
  EXPECT_EQ(closest_match("size", keys), "size_m");  // unit suffix forgotten
  EXPECT_EQ(closest_match("colour", keys), std::nullopt);
}

// Confirms enum name lookups in both directions.
TEST(Helpers, EnumNames) {
  EXPECT_EQ(enum_name(Colour::kRed), "red");
  EXPECT_EQ(enum_from_name<Colour>("green"), Colour::kGreen);
  EXPECT_EQ(enum_from_name<Colour>("blue"), std::nullopt);
}

}  // namespace
}  // namespace safetrack::daemon
