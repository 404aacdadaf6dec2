#include "safetrack/core/scene_model.hpp"

#include <algorithm>
#include <cmath>

#include "safetrack/core/pose2d.hpp"
#include "safetrack/core/track.hpp"

namespace safetrack {
namespace {

MonoTimeNs to_ns(double s) {
  return static_cast<MonoTimeNs>(std::llround(s * 1e9));
}

/// Length and width of cells along their principal axes, each cell counted with its side [m].
struct Extent {
  double length_m{0.0};
  double width_m{0.0};
};

Extent extent_of(std::span<const GridCell> cells, const GridGeometry& g) {
  if (cells.empty()) return {};
  Eigen::Vector2d mean;
  Eigen::Matrix2d spread;
  g.centroid_and_spread(cells, mean, spread);
  const double mx = mean.x();
  const double my = mean.y();
  const double sxx = spread(0, 0);
  const double sxy = spread(0, 1);
  const double syy = spread(1, 1);
  const double angle = 0.5 * std::atan2(2.0 * sxy, sxx - syy);  // major axis
  const double ux = std::cos(angle);
  const double uy = std::sin(angle);
  double u_lo = 0.0;
  double u_hi = 0.0;
  double v_lo = 0.0;
  double v_hi = 0.0;
  for (const GridCell& c : cells) {
    const double dx = g.center_x(c.ix) - mx;
    const double dy = g.center_y(c.iy) - my;
    const double u = ux * dx + uy * dy;
    const double v = -uy * dx + ux * dy;
    u_lo = std::min(u_lo, u);
    u_hi = std::max(u_hi, u);
    v_lo = std::min(v_lo, v);
    v_hi = std::max(v_hi, v);
  }
  return {u_hi - u_lo + g.resolution_m, v_hi - v_lo + g.resolution_m};
}

}  // namespace

SceneModel::SceneModel(const SceneParams& params, const GridGeometry& geometry, int max_tracks)
    : params_(params),
      geometry_(geometry),
      min_age_ns_(to_ns(params.background_min_age_s)),
      gap_ns_(to_ns(params.occupancy_gap_s)),
      window_ns_(to_ns(params.moved_window_s)) {
  // The grid at any heading, wherever the robot is within kRecentreM of the map's centre.
  const double half_diagonal = std::sqrt(0.5) * geometry_.cells_per_side * geometry_.resolution_m;
  side_ =
      2 * static_cast<int>(std::ceil((half_diagonal + kRecentreM) / geometry_.resolution_m)) + 2;
  origin_ = Eigen::Vector2d::Constant(-0.5 * side_ * geometry_.resolution_m);
  structure_reach_ =
      1 + static_cast<int>(std::floor(params_.structure_gap_m / geometry_.resolution_m + 1e-6));
  const auto cells = static_cast<std::size_t>(side_) * static_cast<std::size_t>(side_);
  map_.assign(cells, Cell{});
  shifted_.assign(cells, Cell{});
  label_mark_.assign(cells, 0U);
  label_.assign(cells, 0U);
  queue_.reserve(cells);
  object_mark_of_.assign(cells, 0U);
  object_of_.assign(cells, 0U);
  // Two objects are at least 2 cells apart (structure_reach_ >= 1): at most a quarter of the
  // cells start one.
  objects_.reserve(cells / 4 + 1);
  long_lived_cells_.reserve(2 * geometry_.cell_count());
  const auto n = static_cast<std::size_t>(std::max(max_tracks, 0));
  memory_.reserve(n);
  next_memory_.reserve(n);
  by_id_.reserve(n);
  order_.reserve(n);
}

std::int32_t SceneModel::map_cell_of_point(double x_m, double y_m) const {
  const double ox = T_odom_curr_.x_m + cos_yaw_ * x_m - sin_yaw_ * y_m;
  const double oy = T_odom_curr_.y_m + sin_yaw_ * x_m + cos_yaw_ * y_m;
  const double fx = std::floor((ox - origin_.x()) / geometry_.resolution_m);
  const double fy = std::floor((oy - origin_.y()) / geometry_.resolution_m);
  if (!(fx >= 0.0 && fy >= 0.0 && fx < side_ && fy < side_)) return -1;
  return static_cast<std::int32_t>(fy) * side_ + static_cast<std::int32_t>(fx);
}

std::int32_t SceneModel::map_cell_of(GridCell c) const {
  return map_cell_of_point(geometry_.center_x(c.ix), geometry_.center_y(c.iy));
}

bool SceneModel::current(const Cell& cell) const {
  return cell.last_ns != 0 && cell.last_ns >= forget_before_ns_ &&
         now_ns_ - cell.last_ns <= gap_ns_;
}

MonoTimeNs SceneModel::run_length(std::int32_t m) const {
  const Cell& cell = map_[static_cast<std::size_t>(m)];
  return current(cell) ? cell.last_ns - cell.since_ns : -1;
}

bool SceneModel::long_lived(std::int32_t m) const {
  return run_length(m) >= min_age_ns_;
}

MonoTimeNs SceneModel::longest_run_near(std::int32_t m) const {
  const int mx = m % side_;
  const int my = m / side_;
  MonoTimeNs best = -1;
  for (int y = std::max(my - 1, 0); y <= std::min(my + 1, side_ - 1); ++y) {
    for (int x = std::max(mx - 1, 0); x <= std::min(mx + 1, side_ - 1); ++x) {
      best = std::max(best, run_length(y * side_ + x));
    }
  }
  return best;
}

bool SceneModel::long_lived_near(std::int32_t m) const {
  return longest_run_near(m) >= min_age_ns_;
}

double SceneModel::occupied_for_s(double x_m, double y_m) const {
  const std::int32_t m = map_cell_of_point(x_m, y_m);
  return m < 0 ? 0.0 : 1e-9 * static_cast<double>(std::max<MonoTimeNs>(longest_run_near(m), 0));
}

bool SceneModel::has_moved(std::uint64_t track_id) const {
  const TrackMemory* m = previous_memory(track_id);
  return m != nullptr && m->has_moved;
}

void SceneModel::follow_robot() {
  const double res = geometry_.resolution_m;
  const Eigen::Vector2d centre = origin_ + Eigen::Vector2d::Constant(0.5 * side_ * res);
  const Eigen::Vector2d offset = Eigen::Vector2d(T_odom_curr_.x_m, T_odom_curr_.y_m) - centre;
  if (offset.cwiseAbs().maxCoeff() <= kRecentreM) return;
  // Whole cells only: every cell keeps its exact world-fixed square.
  const auto kx = static_cast<int>(std::lround(offset.x() / res));
  const auto ky = static_cast<int>(std::lround(offset.y() / res));
  for (int y = 0; y < side_; ++y) {
    for (int x = 0; x < side_; ++x) {
      const int sx = x + kx;
      const int sy = y + ky;
      const bool inside = sx >= 0 && sy >= 0 && sx < side_ && sy < side_;
      shifted_[static_cast<std::size_t>(y * side_ + x)] =
          inside ? map_[static_cast<std::size_t>(sy * side_ + sx)] : Cell{};
    }
  }
  map_.swap(shifted_);
  origin_ += res * Eigen::Vector2d(kx, ky);
  ++counters_.map_shifts;
}

const SceneModel::TrackMemory* SceneModel::previous_memory(std::uint64_t id) const {
  const auto it = std::lower_bound(by_id_.begin(), by_id_.end(), id,
                                   [](const IdIndex& e, std::uint64_t v) { return e.id < v; });
  if (it == by_id_.end() || it->id != id) return nullptr;
  return &memory_[it->index];
}

void SceneModel::update(std::span<Track> tracks, std::span<const GridCell> shape_cells,
                        std::span<const GridCell> occupied, MonoTimeNs stamp_ns,
                        const Pose2D& T_prev_curr, bool odometry_reset) {
  // 1. Where the robot is in the odometry frame; an unknown motion forgets the map.
  now_ns_ = stamp_ns;
  if (odometry_reset) {
    forget_before_ns_ = stamp_ns;
    ++counters_.map_resets;
  } else {
    T_odom_curr_ = compose(T_odom_curr_, T_prev_curr);
    cos_yaw_ = std::cos(T_odom_curr_.yaw_rad);  // once per update, not per cell
    sin_yaw_ = std::sin(T_odom_curr_.yaw_rad);
  }
  follow_robot();

  // 2. This cycle's occupied cells.
  for (const GridCell& c : occupied) {
    const std::int32_t m = map_cell_of(c);
    if (m < 0) continue;
    Cell& cell = map_[static_cast<std::size_t>(m)];
    if (!current(cell)) cell.since_ns = stamp_ns;  // a new run of occupancy
    cell.last_ns = stamp_ns;
  }
  label_objects(occupied);

  // 3. Per track.
  const double c = cos_yaw_;
  const double s = sin_yaw_;
  next_memory_.clear();
  counters_.background = 0;
  counters_.candidates = 0;
  for (Track& t : tracks) {
    t.structure_id = 0;
    if (next_memory_.size() >= next_memory_.capacity()) {
      ++counters_.overflow;
      t.static_background = false;
      t.dynamic_candidate = false;
      continue;
    }
    const TrackMemory* previous = previous_memory(t.id);
    TrackMemory m = previous != nullptr ? *previous : TrackMemory{};
    m.id = t.id;
    if (odometry_reset) m.anchors = 0;  // where the past positions lie now is unknown

    std::span<const GridCell> footprint;
    if (static_cast<std::size_t>(t.footprint_first) + t.footprint_count <= shape_cells.size()) {
      footprint = shape_cells.subspan(t.footprint_first, t.footprint_count);
    }
    long_lived_cells_.clear();
    for (const GridCell& cell : footprint) {
      const std::int32_t mc = map_cell_of(cell);
      if (mc >= 0 && long_lived_near(mc) &&
          long_lived_cells_.size() < long_lived_cells_.capacity()) {
        long_lived_cells_.push_back(cell);
      }
    }
    // On the long-lived scene: mostly, or with a long-lived part longer than any person (a wall
    // track whose far end has just come into view: the robot driving along it sees new wall
    // ahead every cycle).
    const bool on_scene =
        !footprint.empty() &&
        (static_cast<double>(long_lived_cells_.size()) >=
             params_.background_min_share * static_cast<double>(footprint.size()) ||
         extent_of(long_lived_cells_, geometry_).length_m > params_.person_max_extent_m);
    const Extent e = extent_of(footprint, geometry_);
    const bool compact = !footprint.empty() && e.length_m <= params_.person_max_extent_m;

    if (t.measured_by != 0) {
      const Eigen::Vector2d p(T_odom_curr_.x_m + c * t.x_m - s * t.y_m,
                              T_odom_curr_.y_m + s * t.x_m + c * t.y_m);
      if (m.anchors == 0) {
        m.anchor[0] = p;
        m.anchor_ns[0] = stamp_ns;
        m.anchors = 1;
      }
      double displacement = 0.0;
      for (std::uint32_t k = 0; k < m.anchors; ++k) {
        displacement = std::max(displacement, (p - m.anchor[k]).norm());
      }
      if (compact && !on_scene && displacement > params_.moved_distance_m) m.has_moved = true;
      // Two anchors, the newer at least half a window after the older: the older is between
      // half a window and a window old (or the birth position of a younger track).
      if (stamp_ns - m.anchor_ns[m.anchors - 1] >= window_ns_ / 2) {
        if (m.anchors == 2) {
          m.anchor[0] = m.anchor[1];
          m.anchor_ns[0] = m.anchor_ns[1];
        }
        m.anchor[1] = p;
        m.anchor_ns[1] = stamp_ns;
        m.anchors = 2;
      }
    }

    if (m.has_moved || t.is_moving) {
      m.background = false;
    } else if (on_scene) {
      m.background = true;
    }
    // Person-sized: the track, and the object its cells belong to in the map (a fragment of a
    // wall seen at a grazing angle is small, the wall is not).
    const bool person_sized = !footprint.empty() && e.length_m >= params_.person_min_extent_m &&
                              e.length_m <= params_.person_max_extent_m &&
                              e.width_m <= params_.person_max_extent_m &&
                              object_length_m(footprint) <= params_.person_max_extent_m;
    t.static_background = m.background;
    t.dynamic_candidate = t.is_moving || m.has_moved || (person_sized && !m.background);
    counters_.background += t.static_background ? 1U : 0U;
    counters_.candidates += t.dynamic_candidate ? 1U : 0U;
    next_memory_.push_back(m);
  }
  memory_.swap(next_memory_);
  by_id_.clear();
  for (std::uint32_t i = 0; i < memory_.size(); ++i) by_id_.push_back({memory_[i].id, i});
  std::sort(by_id_.begin(), by_id_.end(),
            [](const IdIndex& a, const IdIndex& b) { return a.id < b.id; });

  // 4. Structures.
  update_structures(tracks, shape_cells);
}

void SceneModel::label_objects(std::span<const GridCell> occupied) {
  if (++object_mark_ == 0) {
    std::fill(object_mark_of_.begin(), object_mark_of_.end(), 0U);
    object_mark_ = 1;
  }
  objects_.clear();
  const int g = structure_reach_;
  // Only objects with a cell occupied this update: the footprints that ask are on them.
  for (const GridCell& c : occupied) {
    const std::int32_t m = map_cell_of(c);
    if (m < 0 || object_mark_of_[static_cast<std::size_t>(m)] == object_mark_) continue;
    if (objects_.size() >= objects_.capacity()) break;  // cannot happen: see the constructor
    const auto label = static_cast<std::uint32_t>(objects_.size());
    objects_.push_back({});
    ObjectMoments& o = objects_.back();
    queue_.clear();
    object_mark_of_[static_cast<std::size_t>(m)] = object_mark_;
    object_of_[static_cast<std::size_t>(m)] = label;
    queue_.push_back(m);
    for (std::size_t head = 0; head < queue_.size(); ++head) {
      const int mx = queue_[head] % side_;
      const int my = queue_[head] / side_;
      o.n += 1.0;
      o.sx += mx;
      o.sy += my;
      o.sxx += static_cast<double>(mx) * mx;
      o.sxy += static_cast<double>(mx) * my;
      o.syy += static_cast<double>(my) * my;
      for (int y = std::max(my - g, 0); y <= std::min(my + g, side_ - 1); ++y) {
        for (int x = std::max(mx - g, 0); x <= std::min(mx + g, side_ - 1); ++x) {
          const auto n = static_cast<std::size_t>(y * side_ + x);
          if (object_mark_of_[n] == object_mark_ || !current(map_[n])) continue;
          object_mark_of_[n] = object_mark_;
          object_of_[n] = label;
          queue_.push_back(static_cast<std::int32_t>(n));
        }
      }
    }
  }
}

double SceneModel::object_length_m(std::span<const GridCell> footprint) const {
  double longest = 0.0;
  for (const GridCell& cell : footprint) {
    const std::int32_t m = map_cell_of(cell);
    if (m < 0 || object_mark_of_[static_cast<std::size_t>(m)] != object_mark_) continue;
    const ObjectMoments& o = objects_[object_of_[static_cast<std::size_t>(m)]];
    // Principal variance of the cells; a row of n cells has (n^2 - 1) / 12.
    const double mx = o.sx / o.n;
    const double my = o.sy / o.n;
    const double vxx = o.sxx / o.n - mx * mx;
    const double vxy = o.sxy / o.n - mx * my;
    const double vyy = o.syy / o.n - my * my;
    const double half_trace = 0.5 * (vxx + vyy);
    const double lambda =
        half_trace + std::sqrt(std::max(0.25 * (vxx - vyy) * (vxx - vyy) + vxy * vxy, 0.0));
    longest = std::max(longest, std::sqrt(std::max(12.0 * lambda + 1.0, 1.0)));
  }
  return longest * geometry_.resolution_m;
}

void SceneModel::update_structures(std::span<Track> tracks, std::span<const GridCell> shape_cells) {
  order_.clear();
  for (std::uint32_t i = 0; i < tracks.size(); ++i) {
    if (tracks[i].static_background) order_.push_back(i);
  }
  std::sort(order_.begin(), order_.end(),
            [&](std::uint32_t a, std::uint32_t b) { return tracks[a].id < tracks[b].id; });
  if (++mark_ == 0) {
    std::fill(label_mark_.begin(), label_mark_.end(), 0U);
    mark_ = 1;
  }
  counters_.structures = 0;
  const int g = structure_reach_;
  for (const std::uint32_t i : order_) {
    Track& t = tracks[i];
    std::span<const GridCell> footprint;
    if (static_cast<std::size_t>(t.footprint_first) + t.footprint_count <= shape_cells.size()) {
      footprint = shape_cells.subspan(t.footprint_first, t.footprint_count);
    }
    // Part of a structure an older background track reached already?
    std::uint64_t joined = 0;
    for (const GridCell& cell : footprint) {
      const std::int32_t m = map_cell_of(cell);
      if (m < 0 || label_mark_[static_cast<std::size_t>(m)] != mark_) continue;
      const std::uint64_t l = label_[static_cast<std::size_t>(m)];
      joined = joined == 0 ? l : std::min(joined, l);
    }
    if (joined != 0) {
      t.structure_id = joined;
      continue;
    }
    // The oldest track of a new structure: flood its long-lived cells.
    t.structure_id = t.id;
    ++counters_.structures;
    queue_.clear();
    auto visit = [&](std::int32_t m) {
      const auto k = static_cast<std::size_t>(m);
      if (label_mark_[k] == mark_ || queue_.size() >= queue_.capacity()) return;
      label_mark_[k] = mark_;
      label_[k] = t.id;
      queue_.push_back(m);
    };
    for (const GridCell& cell : footprint) {
      const std::int32_t m = map_cell_of(cell);
      if (m >= 0) visit(m);
    }
    for (std::size_t head = 0; head < queue_.size(); ++head) {
      const int mx = queue_[head] % side_;
      const int my = queue_[head] / side_;
      for (int y = std::max(my - g, 0); y <= std::min(my + g, side_ - 1); ++y) {
        for (int x = std::max(mx - g, 0); x <= std::min(mx + g, side_ - 1); ++x) {
          const std::int32_t n = y * side_ + x;
          if (label_mark_[static_cast<std::size_t>(n)] == mark_ || !long_lived(n)) continue;
          visit(n);
        }
      }
    }
  }
}

}  // namespace safetrack
