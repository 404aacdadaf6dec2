#pragma once
// How a Params struct describes its fields, so that one visitor can load them from YAML, validate
// them and print the parameter table, without core knowing about YAML.
//
//   struct GateParams {
//     double gate_m{0.8};  ///< association gate [m]
//     template <typename Archive> void serialize(Archive& a) {
//       a("gate_m", gate_m, Bounds{0.0, 10.0, Bounds::kOpenMin}, "association gate [m]");
//     }
//   };
//
// An Archive is any callable object taking (key, field&, Bounds, description); nested Params
// structs are visited with a.nested("key", sub_params).
#include <limits>

namespace safetrack {

/// Allowed range of a numeric parameter; by default both ends are inclusive.
struct Bounds {
  enum Openness : unsigned { kClosed = 0, kOpenMin = 1, kOpenMax = 2, kOpen = 3 };
  double min{-std::numeric_limits<double>::infinity()};
  double max{std::numeric_limits<double>::infinity()};
  unsigned open{kClosed};

  bool contains(double v) const {
    const bool above = (open & kOpenMin) ? v > min : v >= min;
    const bool below = (open & kOpenMax) ? v < max : v <= max;
    return above && below;
  }
};

/// No bound: used for strings and booleans.
inline constexpr Bounds kAny{};

}  // namespace safetrack
