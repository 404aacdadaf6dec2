#include "safetrack/core/hypotheses.hpp"

#include <algorithm>
#include <cmath>

namespace safetrack {
namespace {

ObjectFeatures features_of(const Cluster& c) {
  ObjectFeatures f;
  f.cell_count = c.cell_count;
  f.points_per_sensor = c.points_per_sensor;
  f.sensor_mask = c.sensor_mask;
  f.min_z_m = c.min_z_m;
  f.max_z_m = c.max_z_m;
  return f;
}

}  // namespace

HypothesisGenerator::HypothesisGenerator(const HypothesisParams& params,
                                         const GridGeometry& geometry, int max_clusters,
                                         int max_tracks, std::size_t max_track_cells)
    : params_(params), geometry_(geometry) {
  const auto clusters = static_cast<std::size_t>(std::max(max_clusters, 0));
  const auto tracks = static_cast<std::size_t>(std::max(max_tracks, 0));
  const std::size_t cells = geometry.cell_count();
  const auto extra = static_cast<std::size_t>(std::max(params.max_extra_hypotheses, 0));
  hypotheses_.reserve(clusters + extra);
  // Each cluster joins at most one composite and is split at most once.
  extra_cells_.reserve(2 * cells);
  cluster_of_.assign(cells, -1);
  part_of_.assign(cells, -1);
  cell_mark_.assign(cells, 0);
  pair_of_cluster_.reserve(clusters);
  // A predicted cell adds at most one (track, cluster) pair; a grown one at most one per cell of
  // its neighbourhood.
  exact_.reserve(std::max(max_track_cells, tracks), clusters);
  if (params.composite_dilation_cells > 0) {
    // A grown shape meets a few more clusters than its cells do; beyond this, pairs are counted
    // as overlap_overflow (never met in the simulated scenes or the benchmark).
    grown_.reserve(std::max(4 * max_track_cells, tracks), clusters);
  }
  majority_track_.reserve(clusters);
  order_.reserve(std::max(clusters, tracks));
  queue_.reserve(cells);
  part_cells_.reserve(kMaxSplitParts + 1);
}

void HypothesisGenerator::generate(const Clustering& clustering, std::span<const TrackShape> tracks,
                                   const FusionGrid* grid) {
  // More clusters than this generator was built for are counted, not used (never allocate).
  const auto all = clustering.clusters();
  const std::size_t room =
      hypotheses_.capacity() - static_cast<std::size_t>(std::max(params_.max_extra_hypotheses, 0));
  const auto clusters = all.first(std::min(all.size(), room));
  counters_.cluster_overflow += all.size() - clusters.size();
  cluster_count_ = clusters.size();
  hypotheses_.clear();
  extra_cells_.clear();

  // Every cluster is a hypothesis, and labels its cells.
  for (std::uint32_t ci = 0; ci < clusters.size(); ++ci) {
    const Cluster& c = clusters[ci];
    Hypothesis h;
    h.kind = HypothesisKind::kCluster;
    h.member_count = 1;
    h.members[0] = ci;
    h.cells = clustering.cells_of(c);
    h.features = features_of(c);
    finish_geometry(h);
    hypotheses_.push_back(h);
    for (const GridCell& cell : h.cells) {
      cluster_of_[geometry_.linear(cell)] = static_cast<std::int32_t>(ci);
    }
  }

  count_overlaps(tracks, 0, exact_);
  if (params_.composite_enabled) {
    if (params_.composite_dilation_cells > 0) {
      count_overlaps(tracks, params_.composite_dilation_cells, grown_);
    }
    add_composites(clustering);
  }
  if (params_.split_enabled) add_splits(clustering, tracks, grid);

  for (const Cluster& c : clusters) {
    for (const GridCell& cell : clustering.cells_of(c)) cluster_of_[geometry_.linear(cell)] = -1;
  }
}

void HypothesisGenerator::OverlapTable::reserve(std::size_t max_pairs, std::size_t clusters) {
  pairs.reserve(max_pairs);
  total.reserve(clusters);
  first.reserve(clusters + 1);
}

void HypothesisGenerator::count_overlaps(std::span<const TrackShape> tracks, int dilation,
                                         OverlapTable& table) {
  table.pairs.clear();
  pair_of_cluster_.assign(cluster_count_, -1);
  auto count_cell = [&](std::uint32_t ti, int ix, int iy) {
    if (!geometry_.contains(ix, iy)) return;
    const std::size_t lin =
        static_cast<std::size_t>(iy) * static_cast<std::size_t>(geometry_.cells_per_side) +
        static_cast<std::size_t>(ix);
    const std::int32_t ci = cluster_of_[lin];
    if (ci < 0) return;
    if (dilation > 0) {
      if (cell_mark_[lin] == mark_) return;  // counted already for this track
      cell_mark_[lin] = mark_;
    }
    std::int32_t& pair = pair_of_cluster_[static_cast<std::size_t>(ci)];
    if (pair >= 0 && table.pairs[static_cast<std::size_t>(pair)].track == ti) {
      ++table.pairs[static_cast<std::size_t>(pair)].cells;
    } else if (table.pairs.size() < table.pairs.capacity()) {
      pair = static_cast<std::int32_t>(table.pairs.size());
      table.pairs.push_back(ShapeOverlap{ti, static_cast<std::uint32_t>(ci), 1});
    } else if (dilation > 0) {
      ++counters_.overlap_overflow;
    }
  };
  for (std::uint32_t ti = 0; ti < tracks.size(); ++ti) {
    if (dilation == 0) {
      for (const GridCell& cell : tracks[ti].cells) count_cell(ti, cell.ix, cell.iy);
      continue;
    }
    if (++mark_ == 0) {
      std::fill(cell_mark_.begin(), cell_mark_.end(), 0U);
      mark_ = 1;
    }
    for (const GridCell& cell : tracks[ti].cells) {
      for (int dy = -dilation; dy <= dilation; ++dy) {
        for (int dx = -dilation; dx <= dilation; ++dx) count_cell(ti, cell.ix + dx, cell.iy + dy);
      }
    }
  }
  const auto min_cells = static_cast<std::uint32_t>(params_.min_overlap_cells);
  std::erase_if(table.pairs, [&](const ShapeOverlap& o) { return o.cells < min_cells; });
  std::sort(table.pairs.begin(), table.pairs.end(),
            [](const ShapeOverlap& a, const ShapeOverlap& b) {
              return a.cluster != b.cluster ? a.cluster < b.cluster : a.track < b.track;
            });
  table.total.assign(cluster_count_, 0);
  table.first.assign(cluster_count_ + 1, 0);
  for (const ShapeOverlap& o : table.pairs) {
    table.total[o.cluster] += o.cells;
    ++table.first[o.cluster + 1];
  }
  for (std::size_t c = 0; c < cluster_count_; ++c) table.first[c + 1] += table.first[c];
}

bool HypothesisGenerator::reserve_extra() {
  if (hypotheses_.size() - cluster_count_ >=
          static_cast<std::size_t>(params_.max_extra_hypotheses) ||
      hypotheses_.size() >= hypotheses_.capacity()) {
    ++counters_.overflow;
    return false;
  }
  return true;
}

void HypothesisGenerator::add_composites(const Clustering& clustering) {
  const OverlapTable& t = params_.composite_dilation_cells > 0 ? grown_ : exact_;
  const auto& pairs = t.pairs;
  const auto& totals = t.total;
  const auto& firsts = t.first;
  // The track each cluster overlaps mostly with, if any.
  majority_track_.assign(cluster_count_, -1);
  order_.clear();
  for (std::uint32_t c = 0; c < cluster_count_; ++c) {
    const std::uint32_t total = totals[c];
    if (total == 0) continue;
    const ShapeOverlap* best = nullptr;
    for (std::uint32_t k = firsts[c]; k < firsts[c + 1]; ++k) {
      if (best == nullptr || pairs[k].cells > best->cells) best = &pairs[k];
    }
    if (static_cast<double>(best->cells) > params_.composite_majority * total) {
      majority_track_[c] = static_cast<std::int32_t>(best->track);
      order_.push_back(c);
    }
  }
  // Group the clusters by that track, largest overlaps first. The best overlap of cluster c is
  // recomputed in the comparator from the sorted overlap list (a handful of entries).
  auto best_cells = [&](std::uint32_t c) {
    std::uint32_t best = 0;
    for (std::uint32_t k = firsts[c]; k < firsts[c + 1]; ++k) {
      if (pairs[k].track == static_cast<std::uint32_t>(majority_track_[c])) {
        best = pairs[k].cells;
      }
    }
    return best;
  };
  std::sort(order_.begin(), order_.end(), [&](std::uint32_t a, std::uint32_t b) {
    if (majority_track_[a] != majority_track_[b]) return majority_track_[a] < majority_track_[b];
    const std::uint32_t oa = best_cells(a);
    const std::uint32_t ob = best_cells(b);
    return oa != ob ? oa > ob : a < b;
  });

  const auto clusters = clustering.clusters();
  const auto max_members = static_cast<std::size_t>(
      std::clamp<int>(params_.composite_max_clusters, 2, static_cast<int>(kMaxHypothesisMembers)));
  for (std::size_t i = 0; i < order_.size();) {
    std::size_t j = i;
    while (j < order_.size() && majority_track_[order_[j]] == majority_track_[order_[i]]) ++j;
    const std::size_t n = std::min(j - i, max_members);
    if (n >= 2 && reserve_extra()) {
      Hypothesis h;
      h.kind = HypothesisKind::kComposite;
      h.made_for_track = majority_track_[order_[i]];
      const std::size_t first = extra_cells_.size();
      for (std::size_t k = 0; k < n; ++k) {
        const std::uint32_t ci = order_[i + k];
        const auto cells = clustering.cells_of(clusters[ci]);
        if (extra_cells_.size() + cells.size() > extra_cells_.capacity()) break;
        extra_cells_.insert(extra_cells_.end(), cells.begin(), cells.end());
        h.members[h.member_count++] = ci;
        h.features.merge(features_of(clusters[ci]));
      }
      if (h.member_count >= 2) {
        h.cells = std::span<const GridCell>(extra_cells_).subspan(first, h.features.cell_count);
        finish_geometry(h);
        hypotheses_.push_back(h);
        ++counters_.composites;
      } else {
        extra_cells_.resize(first);
        ++counters_.overflow;
      }
    }
    i = j;
  }
}

void HypothesisGenerator::add_splits(const Clustering& clustering,
                                     std::span<const TrackShape> tracks, const FusionGrid* grid) {
  const auto clusters = clustering.clusters();
  const auto max_parts = static_cast<std::size_t>(
      std::clamp<int>(params_.split_max_parts, 2, static_cast<int>(kMaxSplitParts)));
  const int side = geometry_.cells_per_side;
  const auto& pairs = exact_.pairs;
  const auto& firsts = exact_.first;
  for (std::uint32_t c = 0; c < cluster_count_; ++c) {
    // Tracks this cluster overlaps largely with, largest overlap first.
    order_.clear();
    for (std::uint32_t k = firsts[c]; k < firsts[c + 1]; ++k) {
      const ShapeOverlap& o = pairs[k];
      if (!tracks[o.track].may_split) continue;
      const auto predicted = static_cast<double>(tracks[o.track].cells.size());
      if (static_cast<double>(o.cells) >= params_.split_min_track_share * predicted) {
        order_.push_back(k);
      }
    }
    if (order_.size() < 2) continue;
    std::sort(order_.begin(), order_.end(), [&](std::uint32_t a, std::uint32_t b) {
      return pairs[a].cells != pairs[b].cells ? pairs[a].cells > pairs[b].cells
                                              : pairs[a].track < pairs[b].track;
    });
    const std::size_t parts = std::min(order_.size(), max_parts);
    const Cluster& cluster = clusters[c];
    const auto cells = clustering.cells_of(cluster);
    const auto ci = static_cast<std::int32_t>(c);

    // Seeds: the cluster's cells inside each track's predicted shape. A cell two tracks claim
    // goes to the track whose predicted position is nearer.
    queue_.clear();
    for (std::size_t p = 0; p < parts; ++p) {
      const TrackShape& shape = tracks[pairs[order_[p]].track];
      for (const GridCell& cell : shape.cells) {
        if (!geometry_.contains(cell.ix, cell.iy)) continue;
        const std::size_t lin = geometry_.linear(cell);
        if (cluster_of_[lin] != ci) continue;
        std::int32_t& label = part_of_[lin];
        if (label < 0) {
          label = static_cast<std::int32_t>(p);
          queue_.push_back(static_cast<std::uint32_t>(lin));
        } else if (label != static_cast<std::int32_t>(p)) {
          const TrackShape& other = tracks[pairs[order_[static_cast<std::size_t>(label)]].track];
          const double x = geometry_.center_x(cell.ix);
          const double y = geometry_.center_y(cell.iy);
          const double d_this = std::hypot(x - shape.x_m, y - shape.y_m);
          const double d_other = std::hypot(x - other.x_m, y - other.y_m);
          if (d_this < d_other) label = static_cast<std::int32_t>(p);
        }
      }
    }
    // Breadth-first through the cluster: every cell goes to the nearest seed's part.
    for (std::size_t head = 0; head < queue_.size(); ++head) {
      const std::uint32_t lin = queue_[head];
      const int ix = static_cast<int>(lin % static_cast<std::uint32_t>(side));
      const int iy = static_cast<int>(lin / static_cast<std::uint32_t>(side));
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          if ((dx == 0 && dy == 0) || !geometry_.contains(ix + dx, iy + dy)) continue;
          const std::size_t next =
              static_cast<std::size_t>(iy + dy) * static_cast<std::size_t>(side) +
              static_cast<std::size_t>(ix + dx);
          if (cluster_of_[next] != ci || part_of_[next] >= 0) continue;
          part_of_[next] = part_of_[lin];
          queue_.push_back(static_cast<std::uint32_t>(next));
        }
      }
    }

    part_cells_.assign(parts + 1, 0);
    for (const GridCell& cell : cells) {
      const std::int32_t p = part_of_[geometry_.linear(cell)];
      if (p >= 0) ++part_cells_[static_cast<std::size_t>(p) + 1];
    }
    std::size_t non_empty = 0;
    for (std::size_t p = 0; p < parts; ++p) non_empty += part_cells_[p + 1] > 0 ? 1 : 0;
    const std::size_t first = extra_cells_.size();
    const bool fits = extra_cells_.size() + cells.size() <= extra_cells_.capacity();
    if (non_empty >= 2 && fits) {
      for (std::size_t p = 0; p < parts; ++p) part_cells_[p + 1] += part_cells_[p];
      extra_cells_.resize(first + part_cells_[parts]);  // within capacity: no allocation
      std::array<std::uint32_t, kMaxSplitParts> fill{};
      for (const GridCell& cell : cells) {
        const std::int32_t p = part_of_[geometry_.linear(cell)];
        if (p < 0) continue;
        const auto pi = static_cast<std::size_t>(p);
        extra_cells_[first + part_cells_[pi] + fill[pi]++] = cell;
      }
      std::int8_t part_index = 0;
      for (std::size_t p = 0; p < parts; ++p) {
        const std::uint32_t n = part_cells_[p + 1] - part_cells_[p];
        if (n == 0 || !reserve_extra()) continue;
        Hypothesis h;
        h.kind = HypothesisKind::kSplit;
        h.member_count = 1;
        h.members[0] = c;
        h.part = part_index++;
        h.made_for_track = static_cast<std::int32_t>(pairs[order_[p]].track);
        h.cells = std::span<const GridCell>(extra_cells_).subspan(first + part_cells_[p], n);
        if (grid != nullptr) {
          bool first_feature = true;
          for (const GridCell& cell : h.cells) {
            const CellFeatures* f = grid->features(cell.ix, cell.iy);
            if (f == nullptr) continue;
            h.features.min_z_m =
                first_feature ? f->min_z_m : std::min(h.features.min_z_m, f->min_z_m);
            h.features.max_z_m =
                first_feature ? f->max_z_m : std::max(h.features.max_z_m, f->max_z_m);
            first_feature = false;
            for (std::size_t s = 0; s < kMaxSensors; ++s) {
              h.features.points_per_sensor[s] += f->points_per_sensor[s];
              if (f->points_per_sensor[s] > 0) h.features.sensor_mask |= 1U << s;
            }
          }
          h.features.cell_count = n;
        } else {
          h.features = features_of(cluster);
          h.features.cell_count = n;
          const double share = static_cast<double>(n) / static_cast<double>(cluster.cell_count);
          for (std::size_t s = 0; s < kMaxSensors; ++s) {
            h.features.points_per_sensor[s] = static_cast<std::uint32_t>(
                std::lround(share * static_cast<double>(cluster.points_per_sensor[s])));
          }
        }
        finish_geometry(h);
        hypotheses_.push_back(h);
        ++counters_.split_parts;
      }
    }
    for (const GridCell& cell : cells) part_of_[geometry_.linear(cell)] = -1;
  }
}

void HypothesisGenerator::finish_geometry(Hypothesis& h) const {
  const auto n = static_cast<double>(h.cells.size());
  if (h.cells.empty()) return;
  double sx = 0.0;
  double sy = 0.0;
  for (const GridCell& c : h.cells) {
    sx += geometry_.center_x(c.ix);
    sy += geometry_.center_y(c.iy);
  }
  const double mx = sx / n;
  const double my = sy / n;
  double sxx = 0.0;
  double sxy = 0.0;
  double syy = 0.0;
  for (const GridCell& c : h.cells) {
    const double dx = geometry_.center_x(c.ix) - mx;
    const double dy = geometry_.center_y(c.iy) - my;
    sxx += dx * dx;
    sxy += dx * dy;
    syy += dy * dy;
  }
  h.position = Eigen::Vector2d(mx, my);
  h.spread << sxx / n, sxy / n, sxy / n, syy / n;
}

}  // namespace safetrack
