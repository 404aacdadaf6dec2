#include "safetrack/calibration/temporal_median.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

namespace safetrack::calibration {

bool temporal_median(std::span<const std::span<const std::uint16_t>> frames,
                     std::span<std::uint16_t> out, double min_valid_fraction) {
  if (frames.empty()) return false;
  for (const auto& f : frames) {
    if (f.size() != out.size()) return false;
  }
  const auto needed = static_cast<std::size_t>(
      std::max(1.0, std::ceil(min_valid_fraction * static_cast<double>(frames.size()))));
  std::vector<std::uint16_t> values;
  values.reserve(frames.size());
  for (std::size_t i = 0; i < out.size(); ++i) {
    values.clear();
    for (const auto& f : frames) {
      if (f[i] != 0) values.push_back(f[i]);
    }
    if (values.size() < needed) {
      out[i] = 0;
      continue;
    }
    const auto mid = values.begin() + static_cast<std::ptrdiff_t>((values.size() - 1) / 2);
    std::nth_element(values.begin(), mid, values.end());
    out[i] = *mid;
  }
  return true;
}

}  // namespace safetrack::calibration
