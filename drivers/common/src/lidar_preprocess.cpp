#include <algorithm>
#include <cmath>
#include <numbers>

#include "safetrack/drivers/lidar_scan.hpp"

namespace safetrack::drivers {
namespace {

constexpr double kDegPerRad = 180.0 / std::numbers::pi;

/// Distance from (px, py) to the segment a-b, squared.
double segment_distance_sq(double px, double py, double ax, double ay, double bx, double by) {
  const double dx = bx - ax;
  const double dy = by - ay;
  const double len_sq = dx * dx + dy * dy;
  double t = len_sq > 0.0 ? ((px - ax) * dx + (py - ay) * dy) / len_sq : 0.0;
  t = std::clamp(t, 0.0, 1.0);
  const double ex = ax + t * dx - px;
  const double ey = ay + t * dy - py;
  return ex * ex + ey * ey;
}

bool in_mask(double angle_deg, const AngleMask& m) {
  const double width = m.end_deg - m.begin_deg;
  if (width <= 0.0) return false;
  if (width >= 360.0) return true;
  double rel = angle_deg - m.begin_deg;  // scan angles are within a few turns: no fmod needed
  while (rel < 0.0) rel += 360.0;
  while (rel >= 360.0) rel -= 360.0;
  return rel < width;  // [begin, end)
}

}  // namespace

LidarPreprocessor::LidarPreprocessor(const LidarPreprocessParams& params, const SensorMount& mount)
    : params_(params), mount_(mount) {
  if (params_.footprint.size() < 3) params_.footprint.clear();  // not a polygon: no self-filter
  if (!params_.footprint.empty()) {
    fp_min_x_ = fp_max_x_ = params_.footprint.front().x_m;
    fp_min_y_ = fp_max_y_ = params_.footprint.front().y_m;
    for (const FootprintPoint& p : params_.footprint) {
      fp_min_x_ = std::min(fp_min_x_, p.x_m);
      fp_max_x_ = std::max(fp_max_x_, p.x_m);
      fp_min_y_ = std::min(fp_min_y_, p.y_m);
      fp_max_y_ = std::max(fp_max_y_, p.y_m);
    }
    const double pad = std::max(0.0, params_.footprint_padding_m);
    fp_min_x_ -= pad;
    fp_max_x_ += pad;
    fp_min_y_ -= pad;
    fp_max_y_ += pad;
  }
  shadow_tan_ =
      params_.shadow_angle_deg > 0.0 ? std::tan(params_.shadow_angle_deg / kDegPerRad) : 0.0;
}

bool LidarPreprocessor::in_footprint(double x, double y) const {
  const auto& poly = params_.footprint;
  if (poly.empty()) return false;
  if (x < fp_min_x_ || x > fp_max_x_ || y < fp_min_y_ || y > fp_max_y_) return false;
  // Crossing number: inside the polygon itself?
  bool inside = false;
  const std::size_t n = poly.size();
  for (std::size_t i = 0, j = n - 1; i < n; j = i++) {
    const double xi = poly[i].x_m, yi = poly[i].y_m, xj = poly[j].x_m, yj = poly[j].y_m;
    if ((yi > y) != (yj > y) && x < (xj - xi) * (y - yi) / (yj - yi) + xi) inside = !inside;
  }
  if (inside) return true;
  // Within the padding of an edge?
  const double pad = params_.footprint_padding_m;
  if (pad <= 0.0) return false;
  const double pad_sq = pad * pad;
  for (std::size_t i = 0, j = n - 1; i < n; j = i++) {
    if (segment_distance_sq(x, y, poly[j].x_m, poly[j].y_m, poly[i].x_m, poly[i].y_m) <= pad_sq) {
      return true;
    }
  }
  return false;
}

std::size_t LidarPreprocessor::run(const LidarScan& scan, std::span<ObstaclePoint> out,
                                   PreprocessCounters& counters) const {
  counters = PreprocessCounters{};
  const std::span<const float> r = scan.ranges_m;
  const std::size_t n = r.size();
  const double min_r = params_.min_range_m;
  const double max_r = params_.max_range_m;
  const auto usable = [&](std::size_t i) {
    const double v = r[i];
    return std::isfinite(v) && v > 0.0 && v >= min_r && v <= max_r;
  };
  // Veiling test of a neighbour pair (constant per scan): with the farther range rf and the
  // nearer rn, the segment between the two points makes an angle phi with the farther beam where
  // tan(phi) = rn sin|d| / (rf - rn cos d). phi below the threshold: the farther point is a
  // mixed pixel (or a shadow) behind a depth edge. Only the farther point is ever removed, so a
  // real foreground edge, even one beam wide, is kept.
  const double s_inc = std::abs(std::sin(scan.angle_increment_rad));
  const double c_inc = std::cos(scan.angle_increment_rad);
  const auto veils = [&](double ri, double rj) {  // is point i (range ri) veiled by j (rj)?
    if (ri <= rj) return false;                   // only the farther point of a pair
    const double denom = ri - rj * c_inc;
    return denom > 0.0 && rj * s_inc < shadow_tan_ * denom;
  };
  const bool shadow_on = shadow_tan_ > 0.0 && s_inc > 0.0;
  const bool mask_on = !params_.masks.empty();
  const double mx = mount_.x_m, my = mount_.y_m;
  const auto z = static_cast<float>(mount_.z_m);

  // Beam direction in the base frame by rotation recurrence, re-seeded exactly every 64 beams
  // (one sin/cos pair per 64 beams instead of per beam).
  const double base0 = scan.angle_min_rad + mount_.yaw_rad;
  const double ci = std::cos(scan.angle_increment_rad);
  const double si = std::sin(scan.angle_increment_rad);
  double c = 1.0, s = 0.0;
  std::size_t written = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if ((i & 63U) == 0) {
      const double a = base0 + static_cast<double>(i) * scan.angle_increment_rad;
      c = std::cos(a);
      s = std::sin(a);
    } else {
      const double c2 = c * ci - s * si;
      s = s * ci + c * si;
      c = c2;
    }
    const double ri = r[i];
    if (!std::isfinite(ri) || ri <= 0.0) {
      ++counters.invalid;
      continue;
    }
    if (ri < min_r || ri > max_r) {
      ++counters.out_of_range;
      continue;
    }
    if (mask_on) {
      const double a_deg =
          (scan.angle_min_rad + static_cast<double>(i) * scan.angle_increment_rad) * kDegPerRad;
      bool masked = false;
      for (const AngleMask& m : params_.masks) masked = masked || in_mask(a_deg, m);
      if (masked) {
        ++counters.masked;
        continue;
      }
    }
    const double x = mx + ri * c;
    const double y = my + ri * s;
    if (in_footprint(x, y)) {
      ++counters.self_hits;
      continue;
    }
    if (shadow_on && ((i > 0 && usable(i - 1) && veils(ri, r[i - 1])) ||
                      (i + 1 < n && usable(i + 1) && veils(ri, r[i + 1])))) {
      ++counters.shadows;
      continue;
    }
    if (written >= out.size()) {
      ++counters.dropped_full;
      continue;
    }
    out[written++] = ObstaclePoint{static_cast<float>(x), static_cast<float>(y), z};
    ++counters.kept;
  }
  return written;
}

}  // namespace safetrack::drivers
