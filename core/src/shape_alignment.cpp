#include "safetrack/core/shape_alignment.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace safetrack {
namespace {

using Node = detail::AlignmentNode;
using LocalCell = detail::AlignmentLocalCell;

struct Box {
  int x0, x1, y0, y1;
};

/// Copies `in` into `out` (capacity already reserved) as a sorted set of distinct cells.
void distinct_cells(std::span<const GridCell> in, std::vector<GridCell>& out) {
  out.assign(in.begin(), in.end());
  std::sort(out.begin(), out.end(), [](const GridCell& a, const GridCell& b) {
    return a.iy != b.iy ? a.iy < b.iy : a.ix < b.ix;
  });
  out.erase(std::unique(
                out.begin(), out.end(),
                [](const GridCell& a, const GridCell& b) { return a.ix == b.ix && a.iy == b.iy; }),
            out.end());
}

struct Bbox {
  int x0{std::numeric_limits<int>::max()};
  int x1{std::numeric_limits<int>::min()};
  int y0{std::numeric_limits<int>::max()};
  int y1{std::numeric_limits<int>::min()};
};

Bbox bbox_of(std::span<const GridCell> cells) {
  Bbox b;
  for (const GridCell& c : cells) {
    b.x0 = std::min<int>(b.x0, c.ix);
    b.x1 = std::max<int>(b.x1, c.ix);
    b.y0 = std::min<int>(b.y0, c.iy);
    b.y1 = std::max<int>(b.y1, c.iy);
  }
  return b;
}

/// Tie order of displacements: (dx^2 + dy^2, dx, dy), smaller first.
bool key_less(int ax, int ay, int bx, int by) {
  const int an = ax * ax + ay * ay;
  const int bn = bx * bx + by * by;
  if (an != bn) return an < bn;
  if (ax != bx) return ax < bx;
  return ay < by;
}

/// Smallest dx^2 + dy^2 over a box of displacements.
int min_norm2(const Box& b) {
  const int x = b.x0 > 0 ? b.x0 : (b.x1 < 0 ? b.x1 : 0);
  const int y = b.y0 > 0 ? b.y0 : (b.y1 < 0 ? b.y1 : 0);
  return x * x + y * y;
}

int min_norm2(const Node& n) {
  return min_norm2(Box{n.x0, n.x1, n.y0, n.y1});
}

}  // namespace

/// One alignment over a workspace. The search variable is e, the displacement of the smaller
/// shape S onto the larger L: e = d when S is the track shape (sign +1), e = -d when S is the
/// hypothesis (sign -1), because overlap(d) = |{h in H : h - d in T}|.
class AlignmentSearch {
 public:
  AlignmentSearch(std::span<const GridCell> track_shape, std::span<const GridCell> hypothesis_shape,
                  const AlignmentParams& params, AlignmentWorkspace& w)
      : w_(w), radius_(params.search_radius_cells) {
    ready_ = prepare(track_shape, hypothesis_shape);
  }

  AlignmentResult branch_and_bound() {
    if (!ready_) return result_;
    build_summed_area_table();
    AlignmentResult& r = result_;
    const int max_possible = static_cast<int>(w_.small_.size());

    // Start from d = 0: exact, and first in the tie order.
    best_ = bound(Box{0, 0, 0, 0}, 0);
    r.zero_overlap_cells = best_;
    r.nodes_expanded = 1;
    if (best_ < max_possible && radius_ > 0) {
      w_.stack_.clear();
      w_.stack_.push_back(Node{-radius_, radius_, -radius_, radius_, max_possible});
      while (!w_.stack_.empty()) {
        const Node node = w_.stack_.back();
        w_.stack_.pop_back();
        if (node.bound < need_for(min_norm2(node))) continue;  // the best improved since
        expand(node);
      }
    }
    return finish(sign_ * best_ex_, sign_ * best_ey_);
  }

  AlignmentResult brute_force() {
    if (!ready_) return result_;
    std::uint8_t* bitmap = w_.bitmap_.data();
    std::fill(bitmap, bitmap + static_cast<std::ptrdiff_t>(width_) * height_, 0);
    for (const GridCell& c : large_) {
      const int x = c.ix - rx0_;
      const int y = c.iy - ry0_;
      if (x < 0 || y < 0 || x >= width_ || y >= height_) continue;
      bitmap[static_cast<std::ptrdiff_t>(y) * width_ + x] = 1;
    }
    AlignmentResult& r = result_;
    best_ = -1;
    int best_dx = 0;
    int best_dy = 0;
    for (int ey = -radius_; ey <= radius_; ++ey) {
      for (int ex = -radius_; ex <= radius_; ++ex) {
        int overlap = 0;
        for (const LocalCell& c : w_.small_) {
          const int x = c.x + ex;
          const int y = c.y + ey;
          if (x >= 0 && y >= 0 && x < width_ && y < height_ &&
              bitmap[static_cast<std::ptrdiff_t>(y) * width_ + x] != 0) {
            ++overlap;
          }
        }
        ++r.nodes_expanded;
        const int dx = sign_ * ex;
        const int dy = sign_ * ey;
        if (dx == 0 && dy == 0) r.zero_overlap_cells = overlap;
        if (overlap > best_ || (overlap == best_ && key_less(dx, dy, best_dx, best_dy))) {
          best_ = overlap;
          best_dx = dx;
          best_dy = dy;
        }
      }
    }
    return finish(best_dx, best_dy);
  }

 private:
  /// Checks capacities, builds the distinct cell sets and the region. @return false if result_
  /// is already final.
  bool prepare(std::span<const GridCell> track_shape, std::span<const GridCell> hypothesis_shape) {
    AlignmentResult& r = result_;
    r.status = AlignmentStatus::kTooLarge;
    if (radius_ < 0 || radius_ > w_.max_radius_ || track_shape.size() > w_.max_cells_ ||
        hypothesis_shape.size() > w_.max_cells_) {
      return false;
    }
    distinct_cells(track_shape, w_.track_);
    distinct_cells(hypothesis_shape, w_.hypothesis_);
    r.track_cells = static_cast<int>(w_.track_.size());
    r.hypothesis_cells = static_cast<int>(w_.hypothesis_.size());
    if (w_.track_.empty() || w_.hypothesis_.empty()) {
      r.status = AlignmentStatus::kEmptyShape;
      return false;
    }
    sign_ = w_.track_.size() <= w_.hypothesis_.size() ? 1 : -1;
    const std::span<const GridCell> small = sign_ > 0 ? w_.track_ : w_.hypothesis_;
    large_ = sign_ > 0 ? w_.hypothesis_ : w_.track_;
    // Only the part of L that S can reach within the radius matters.
    const Bbox sb = bbox_of(small);
    const Bbox lb = bbox_of(large_);
    rx0_ = std::max(lb.x0, sb.x0 - radius_);
    ry0_ = std::max(lb.y0, sb.y0 - radius_);
    const int rx1 = std::min(lb.x1, sb.x1 + radius_);
    const int ry1 = std::min(lb.y1, sb.y1 + radius_);
    if (rx0_ > rx1 || ry0_ > ry1) {
      r.status = AlignmentStatus::kNoOverlap;  // out of each other's reach
      return false;
    }
    width_ = rx1 - rx0_ + 1;
    height_ = ry1 - ry0_ + 1;
    if (static_cast<std::size_t>(width_ + 1) * static_cast<std::size_t>(height_ + 1) >
        w_.max_area_) {
      r.status = AlignmentStatus::kTooLarge;
      return false;
    }
    w_.small_.clear();
    for (const GridCell& c : small) w_.small_.push_back({c.ix - rx0_, c.iy - ry0_});
    return true;
  }

  /// P[y][x] = cells of L with local coordinates x' < x, y' < y.
  void build_summed_area_table() {
    stride_ = width_ + 1;
    std::int32_t* sat = w_.sat_.data();
    std::fill(sat, sat + static_cast<std::ptrdiff_t>(stride_) * (height_ + 1), 0);
    for (const GridCell& c : large_) {
      const int x = c.ix - rx0_;
      const int y = c.iy - ry0_;
      if (x < 0 || y < 0 || x >= width_ || y >= height_) continue;
      sat[static_cast<std::ptrdiff_t>(y + 1) * stride_ + x + 1] = 1;  // distinct: 0 or 1
    }
    for (int y = 1; y <= height_; ++y) {
      std::int32_t* row = sat + static_cast<std::ptrdiff_t>(y) * stride_;
      const std::int32_t* above = row - stride_;
      for (int x = 1; x <= width_; ++x) row[x] += row[x - 1] + above[x] - above[x - 1];
    }
  }

  /// Upper bound of the overlap over a box of e (exact for a single displacement), or some
  /// value below `need` as soon as the bound cannot reach `need`.
  int bound(const Box& b, int need) const {
    const std::int32_t* sat = w_.sat_.data();
    const int n = static_cast<int>(w_.small_.size());
    int count = 0;
    for (int i = 0; i < n; ++i) {
      const LocalCell& c = w_.small_[static_cast<std::size_t>(i)];
      const int ax = std::max(c.x + b.x0, 0);
      const int ay = std::max(c.y + b.y0, 0);
      const int bx = std::min(c.x + b.x1, width_ - 1);
      const int by = std::min(c.y + b.y1, height_ - 1);
      if (ax <= bx && ay <= by) {
        const std::int32_t* top = sat + static_cast<std::ptrdiff_t>(by + 1) * stride_;
        const std::int32_t* bottom = sat + static_cast<std::ptrdiff_t>(ay) * stride_;
        if (top[bx + 1] - bottom[bx + 1] - top[ax] + bottom[ax] > 0) ++count;
      }
      const int left = n - 1 - i;
      if (count + left < need) return count + left;
    }
    return count;
  }

  /// The bound a box needs to be worth a visit: a tie if it may hold a displacement before the
  /// best in the tie order (norm is symmetric in the sign), else better than the best.
  int need_for(int box_min_norm2) const {
    return box_min_norm2 <= best_ex_ * best_ex_ + best_ey_ * best_ey_ ? best_ : best_ + 1;
  }

  /// Splits a box into up to four halves; evaluates single displacements at once and pushes the
  /// other children so that the most promising (highest bound, then nearest zero) pops first.
  void expand(const Node& box) {
    const int mx = (box.x0 + box.x1) >> 1;  // floor, also for negative values (C++20)
    const int my = (box.y0 + box.y1) >> 1;
    const int nx = box.x1 > box.x0 ? 2 : 1;
    const int ny = box.y1 > box.y0 ? 2 : 1;
    w_.children_.clear();
    for (int i = 0; i < nx; ++i) {
      for (int j = 0; j < ny; ++j) {
        const Box c{nx == 1 || i == 0 ? box.x0 : mx + 1, nx == 1 || i == 1 ? box.x1 : mx,
                    ny == 1 || j == 0 ? box.y0 : my + 1, ny == 1 || j == 1 ? box.y1 : my};
        const bool single = c.x0 == c.x1 && c.y0 == c.y1;
        if (single && c.x0 == 0 && c.y0 == 0) continue;  // evaluated first
        const int need = need_for(min_norm2(c));
        const int b = bound(c, need);
        ++result_.nodes_expanded;
        if (b < need) continue;
        if (single) {
          // b is the exact overlap of this displacement.
          if (b > best_ ||
              key_less(sign_ * c.x0, sign_ * c.y0, sign_ * best_ex_, sign_ * best_ey_)) {
            best_ = b;
            best_ex_ = c.x0;
            best_ey_ = c.y0;
          }
          continue;
        }
        w_.children_.push_back(Node{c.x0, c.x1, c.y0, c.y1, b});
      }
    }
    std::sort(w_.children_.begin(), w_.children_.end(), [](const Node& a, const Node& b) {
      if (a.bound != b.bound) return a.bound < b.bound;
      return min_norm2(a) > min_norm2(b);
    });
    for (const Node& c : w_.children_) w_.stack_.push_back(c);
  }

  AlignmentResult finish(int dx, int dy) {
    AlignmentResult& r = result_;
    if (best_ <= 0) {
      r.overlap_cells = 0;
      r.status = AlignmentStatus::kNoOverlap;
      return r;
    }
    r.overlap_cells = best_;
    r.status = AlignmentStatus::kAligned;
    r.dx_cells = dx;
    r.dy_cells = dy;
    return r;
  }

  AlignmentWorkspace& w_;
  int radius_;
  bool ready_{false};
  AlignmentResult result_;
  int sign_{1};
  std::span<const GridCell> large_;
  int rx0_{0};
  int ry0_{0};
  int width_{0};
  int height_{0};
  int stride_{1};
  int best_{0};
  int best_ex_{0};
  int best_ey_{0};
};

AlignmentWorkspace::AlignmentWorkspace(const AlignmentParams& params)
    : max_radius_(std::max(0, params.search_radius_cells)),
      max_cells_(static_cast<std::size_t>(std::max(1, params.max_shape_cells))),
      max_area_(static_cast<std::size_t>(std::max(1, params.max_extent_cells) + 1) *
                static_cast<std::size_t>(std::max(1, params.max_extent_cells) + 1)) {
  track_.reserve(max_cells_);
  hypothesis_.reserve(max_cells_);
  small_.reserve(max_cells_);
  sat_.resize(max_area_);
  bitmap_.resize(max_area_);
  // Depth first with at most four children per split: the stack holds at most three siblings
  // per level below the root, plus the children of the deepest box.
  int depth = 1;
  while ((1 << (depth - 1)) < 2 * max_radius_ + 1) ++depth;
  stack_.reserve(static_cast<std::size_t>(3 * depth + 8));
  children_.reserve(4);
}

AlignmentResult align_shapes(std::span<const GridCell> track_shape,
                             std::span<const GridCell> hypothesis_shape,
                             const AlignmentParams& params, AlignmentWorkspace& workspace) {
  return AlignmentSearch(track_shape, hypothesis_shape, params, workspace).branch_and_bound();
}

AlignmentResult align_shapes_brute_force(std::span<const GridCell> track_shape,
                                         std::span<const GridCell> hypothesis_shape,
                                         const AlignmentParams& params,
                                         AlignmentWorkspace& workspace) {
  return AlignmentSearch(track_shape, hypothesis_shape, params, workspace).brute_force();
}

std::size_t predict_shape(std::span<const GridCell> cells, const CellGeometry& geometry,
                          const Pose2D& T_prev_curr, double shift_x_m, double shift_y_m,
                          std::span<GridCell> out) {
  // p_curr = R(-yaw) (p_prev + shift - t), with T_prev_curr = (t, yaw).
  const double c = std::cos(T_prev_curr.yaw_rad);
  const double s = std::sin(T_prev_curr.yaw_rad);
  const double res = geometry.resolution_m;
  std::size_t n = 0;
  for (const GridCell& cell : cells) {
    if (n >= out.size()) break;
    const double px = geometry.origin_m + (cell.ix + 0.5) * res + shift_x_m - T_prev_curr.x_m;
    const double py = geometry.origin_m + (cell.iy + 0.5) * res + shift_y_m - T_prev_curr.y_m;
    const double x = c * px + s * py;
    const double y = -s * px + c * py;
    const double fx = std::floor((x - geometry.origin_m) / res);
    const double fy = std::floor((y - geometry.origin_m) / res);
    if (!(fx >= 0.0 && fy >= 0.0 && fx < geometry.cells_per_side && fy < geometry.cells_per_side)) {
      continue;  // left the grid (or not finite)
    }
    out[n++] = GridCell{static_cast<std::int16_t>(fx), static_cast<std::int16_t>(fy)};
  }
  return n;
}

}  // namespace safetrack
