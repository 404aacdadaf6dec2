#include "safetrack/eval/clear_mot.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

namespace safetrack::eval {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

double distance_to_shape(const sim::Shape& s, double x, double y) {
  if (s.kind == sim::Shape::Kind::kCircle) {
    return std::max(0.0, std::hypot(x - s.cx_m, y - s.cy_m) - s.radius_m);
  }
  const double c = std::cos(s.yaw_rad);
  const double sn = std::sin(s.yaw_rad);
  const double lx = c * (x - s.cx_m) + sn * (y - s.cy_m);
  const double ly = -sn * (x - s.cx_m) + c * (y - s.cy_m);
  const double ox = std::max(0.0, std::abs(lx) - s.half_x_m);
  const double oy = std::max(0.0, std::abs(ly) - s.half_y_m);
  return std::hypot(ox, oy);
}

}  // namespace

double MotRow::mota() const {
  if (gt == 0) return misses + false_positives + id_switches == 0 ? 1.0 : -kInf;
  return 1.0 -
         static_cast<double>(misses + false_positives + id_switches) / static_cast<double>(gt);
}

double MotRow::motp_m() const {
  return matches == 0 ? 0.0 : distance_sum_m / static_cast<double>(matches);
}

double distance_to_footprint(std::span<const sim::Shape> shapes, double x_m, double y_m) {
  double best = kInf;
  for (const sim::Shape& s : shapes) best = std::min(best, distance_to_shape(s, x_m, y_m));
  return best;
}

std::vector<int> hungarian_assignment(std::span<const double> cost, int rows, int cols) {
  std::vector<int> result(static_cast<std::size_t>(rows), -1);
  if (rows == 0 || cols == 0) return result;
  // Forbidden pairs cost more than any set of allowed pairs can: the optimum has the most
  // allowed pairs, and among those the smallest sum.
  double allowed_sum = 0.0;
  for (const double c : cost) {
    if (c >= 0.0) allowed_sum += c;
  }
  const double forbidden = 1.0 + 2.0 * allowed_sum + 1e6;
  // Shortest augmenting paths with potentials (Kuhn-Munkres, O(n^2 m)); n = min side.
  const bool transpose = rows > cols;
  const int n = transpose ? cols : rows;
  const int m = transpose ? rows : cols;
  auto a = [&](int i, int j) {  // 1-based, i in [1, n], j in [1, m]
    const double c = transpose ? cost[static_cast<std::size_t>((j - 1) * cols + (i - 1))]
                               : cost[static_cast<std::size_t>((i - 1) * cols + (j - 1))];
    return c < 0.0 ? forbidden : c;
  };
  std::vector<double> u(static_cast<std::size_t>(n) + 1, 0.0);
  std::vector<double> v(static_cast<std::size_t>(m) + 1, 0.0);
  std::vector<int> p(static_cast<std::size_t>(m) + 1, 0);
  std::vector<int> way(static_cast<std::size_t>(m) + 1, 0);
  std::vector<double> minv(static_cast<std::size_t>(m) + 1);
  std::vector<char> used(static_cast<std::size_t>(m) + 1);
  for (int i = 1; i <= n; ++i) {
    p[0] = i;
    int j0 = 0;
    std::fill(minv.begin(), minv.end(), kInf);
    std::fill(used.begin(), used.end(), 0);
    do {
      used[static_cast<std::size_t>(j0)] = 1;
      const int i0 = p[static_cast<std::size_t>(j0)];
      double delta = kInf;
      int j1 = 0;
      for (int j = 1; j <= m; ++j) {
        const auto js = static_cast<std::size_t>(j);
        if (used[js]) continue;
        const double cur = a(i0, j) - u[static_cast<std::size_t>(i0)] - v[js];
        if (cur < minv[js]) {
          minv[js] = cur;
          way[js] = j0;
        }
        if (minv[js] < delta) {
          delta = minv[js];
          j1 = j;
        }
      }
      for (int j = 0; j <= m; ++j) {
        const auto js = static_cast<std::size_t>(j);
        if (used[js]) {
          u[static_cast<std::size_t>(p[js])] += delta;
          v[js] -= delta;
        } else {
          minv[js] -= delta;
        }
      }
      j0 = j1;
    } while (p[static_cast<std::size_t>(j0)] != 0);
    do {
      const int j1 = way[static_cast<std::size_t>(j0)];
      p[static_cast<std::size_t>(j0)] = p[static_cast<std::size_t>(j1)];
      j0 = j1;
    } while (j0 != 0);
  }
  for (int j = 1; j <= m; ++j) {
    const int i = p[static_cast<std::size_t>(j)];
    if (i == 0) continue;
    const int r = transpose ? j - 1 : i - 1;
    const int c = transpose ? i - 1 : j - 1;
    if (cost[static_cast<std::size_t>(r * cols + c)] < 0.0) continue;  // forbidden: unmatched
    result[static_cast<std::size_t>(r)] = c;
  }
  return result;
}

MotAccumulator::MotAccumulator(const MotParams& params) : params_(params) {}

void MotAccumulator::add_frame(std::span<const GtObject> gt, std::span<const Hypothesis> hyps) {
  ++summary_.frames;
  const double gate = params_.match_distance_m;
  const std::size_t no = gt.size();
  const std::size_t nh = hyps.size();
  auto centre = [&](std::size_t o, std::size_t h) {
    return std::hypot(hyps[h].x_m - gt[o].x_m, hyps[h].y_m - gt[o].y_m);
  };
  auto gate_distance = [&](std::size_t o, std::size_t h) {
    const double d = centre(o, h);
    if (params_.gate == Gate::kCentre || gt[o].footprint.empty()) return d;
    return std::min(d, distance_to_footprint(gt[o].footprint, hyps[h].x_m, hyps[h].y_m));
  };

  std::vector<int> match_of_object(no, -1);
  std::vector<char> hyp_taken(nh, 0);

  // 1. Keep last correspondences that are still valid.
  for (std::size_t o = 0; o < no; ++o) {
    const auto it = correspondence_.find(gt[o].id);
    if (it == correspondence_.end()) continue;
    for (std::size_t h = 0; h < nh; ++h) {
      if (hyps[h].id != it->second || hyp_taken[h]) continue;
      if (gate_distance(o, h) <= gate) {
        match_of_object[o] = static_cast<int>(h);
        hyp_taken[h] = 1;
      }
      break;
    }
  }

  // 2. Match the rest among the pairs within the gate.
  std::vector<std::size_t> free_o;
  std::vector<std::size_t> free_h;
  for (std::size_t o = 0; o < no; ++o) {
    if (match_of_object[o] < 0) free_o.push_back(o);
  }
  for (std::size_t h = 0; h < nh; ++h) {
    if (!hyp_taken[h]) free_h.push_back(h);
  }
  if (!free_o.empty() && !free_h.empty()) {
    const int rows = static_cast<int>(free_o.size());
    const int cols = static_cast<int>(free_h.size());
    std::vector<double> cost(free_o.size() * free_h.size(), -1.0);
    for (std::size_t r = 0; r < free_o.size(); ++r) {
      for (std::size_t c = 0; c < free_h.size(); ++c) {
        if (gate_distance(free_o[r], free_h[c]) <= gate) {
          cost[r * free_h.size() + c] = centre(free_o[r], free_h[c]);
        }
      }
    }
    if (params_.matching == Matching::kHungarian) {
      const std::vector<int> assignment = hungarian_assignment(cost, rows, cols);
      for (std::size_t r = 0; r < free_o.size(); ++r) {
        if (assignment[r] < 0) continue;
        const std::size_t h = free_h[static_cast<std::size_t>(assignment[r])];
        match_of_object[free_o[r]] = static_cast<int>(h);
        hyp_taken[h] = 1;
      }
    } else {
      std::vector<std::size_t> order(cost.size());
      std::iota(order.begin(), order.end(), 0);
      std::stable_sort(order.begin(), order.end(),
                       [&](std::size_t a, std::size_t b) { return cost[a] < cost[b]; });
      for (const std::size_t k : order) {
        if (cost[k] < 0.0) continue;
        const std::size_t o = free_o[k / free_h.size()];
        const std::size_t h = free_h[k % free_h.size()];
        if (match_of_object[o] >= 0 || hyp_taken[h]) continue;
        match_of_object[o] = static_cast<int>(h);
        hyp_taken[h] = 1;
      }
    }
  }

  // 3. Count.
  for (std::size_t o = 0; o < no; ++o) {
    const GtObject& g = gt[o];
    const int h = match_of_object[o];
    if (h >= 0) correspondence_[g.id] = hyps[static_cast<std::size_t>(h)].id;
    if (!g.evaluated) {
      if (h >= 0) ++summary_.dont_care_matches;
      continue;
    }
    ObjectState& st = objects_[g.id];
    st.cls = g.cls;
    ++st.frames;
    MotRow& r = row(g.cls);
    ++r.gt;
    if (h < 0) {
      ++r.misses;
      st.matched_prev = false;
      continue;
    }
    const Hypothesis& hy = hyps[static_cast<std::size_t>(h)];
    ++r.matches;
    ++st.matched;
    r.distance_sum_m += centre(o, static_cast<std::size_t>(h));
    if (st.has_last && st.last_hypothesis != hy.id) ++r.id_switches;
    if (st.ever_matched && !st.matched_prev) ++r.fragmentations;
    st.has_last = true;
    st.last_hypothesis = hy.id;
    st.ever_matched = true;
    st.matched_prev = true;
  }
  // False positives: of the class of the nearest object within the gate (a duplicate on it),
  // else of the class the track claims (moving: dynamic).
  std::vector<char> static_moving(no, 0);
  for (std::size_t o = 0; o < no; ++o) {
    const int h = match_of_object[o];
    if (gt[o].evaluated && gt[o].cls == ObjectClass::kStatic && h >= 0 &&
        hyps[static_cast<std::size_t>(h)].is_moving) {
      static_moving[o] = 1;
    }
  }
  for (std::size_t h = 0; h < nh; ++h) {
    if (hyp_taken[h]) continue;
    int nearest = -1;
    double nearest_gate = kInf;
    double nearest_centre = kInf;
    for (std::size_t o = 0; o < no; ++o) {
      const double g = gate_distance(o, h);
      const double c = centre(o, h);
      if (g <= gate && (g < nearest_gate || (g == nearest_gate && c < nearest_centre))) {
        nearest = static_cast<int>(o);
        nearest_gate = g;
        nearest_centre = c;
      }
    }
    if (nearest >= 0 && !gt[static_cast<std::size_t>(nearest)].evaluated) {
      ++summary_.dont_care_false_positives;  // a second track on a hidden object
      continue;
    }
    const ObjectClass cls = nearest >= 0        ? gt[static_cast<std::size_t>(nearest)].cls
                            : hyps[h].is_moving ? ObjectClass::kDynamic
                                                : ObjectClass::kStatic;
    MotRow& r = row(cls);
    ++r.false_positives;
    if (nearest >= 0) {
      ++r.false_positives_on_objects;
      if (cls == ObjectClass::kStatic && hyps[h].is_moving) {
        static_moving[static_cast<std::size_t>(nearest)] = 1;
      }
    }
  }

  // Static objects reported moving (by their matched track or a duplicate on them).
  for (std::size_t o = 0; o < no; ++o) {
    const GtObject& g = gt[o];
    if (!g.evaluated || g.cls != ObjectClass::kStatic) continue;
    ObjectState& st = objects_[g.id];
    if (!static_moving[o]) {
      st.moving_run = 0;
      continue;
    }
    ++summary_.static_moving_frames;
    ++st.moving_run;
    if (st.moving_run > summary_.static_longest_moving_run) {
      summary_.static_longest_moving_run = st.moving_run;
      summary_.static_longest_run_object = g.id;
    }
  }
}

MotSummary MotAccumulator::summary() const {
  MotSummary s = summary_;
  for (const auto& [id, st] : objects_) {
    MotRow& r = st.cls == ObjectClass::kStatic ? s.statics : s.dynamic;
    ++r.objects;
    const double ratio =
        st.frames == 0 ? 0.0 : static_cast<double>(st.matched) / static_cast<double>(st.frames);
    if (ratio >= params_.mostly_tracked_ratio) ++r.mostly_tracked;
    if (ratio < params_.mostly_lost_ratio) ++r.mostly_lost;
  }
  MotRow& a = s.all;
  for (const MotRow* r : {&s.dynamic, &s.statics}) {
    a.gt += r->gt;
    a.matches += r->matches;
    a.misses += r->misses;
    a.false_positives += r->false_positives;
    a.false_positives_on_objects += r->false_positives_on_objects;
    a.id_switches += r->id_switches;
    a.fragmentations += r->fragmentations;
    a.distance_sum_m += r->distance_sum_m;
    a.objects += r->objects;
    a.mostly_tracked += r->mostly_tracked;
    a.mostly_lost += r->mostly_lost;
  }
  return s;
}

}  // namespace safetrack::eval
