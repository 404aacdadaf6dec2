#pragma once
// One fusion cycle as a pure unit: sensor batches in, tracks out. The daemon's fusion thread only
// moves batches from the rings into it and the result out to DDS; everything it decides is here,
// so a test can run the exact cycle the daemon runs.
#include <cstdint>
#include <span>

#include "safetrack/core/cluster_tracker.hpp"
#include "safetrack/core/clustering.hpp"
#include "safetrack/core/fusion_grid.hpp"

namespace safetrack {

struct FusionParams {
  GridParams grid;
  ClusteringParams clustering;
  ClusterTrackerParams tracking;
};

struct FusionCycleStats {
  std::uint64_t cycle{0};
  std::uint32_t batches{0};  ///< batches fused this cycle
  std::uint32_t points{0};   ///< points offered this cycle
  std::uint32_t clusters{0};
  std::uint32_t tracks{0};
};

class FusionCycle {
 public:
  /// @note Allocates everything it will ever need here.
  explicit FusionCycle(const FusionParams& params);

  /// Starts a cycle: the grid forgets the previous cycle's points.
  void begin();
  /// Adds one sensor batch (points in the base frame).
  void add_batch(const BatchHeader& header, std::span<const ObstaclePoint> points);
  /// Clusters, associates and updates tracks. `T_prev_curr`: base motion since the last cycle.
  void finish(MonoTimeNs stamp_ns, const Pose2D& T_prev_curr);

  std::span<const Track> tracks() const { return tracker_.tracks(); }
  std::span<const GridCell> footprint(const Track& t) const { return tracker_.footprint(t); }
  const FusionGrid& grid() const { return grid_; }
  const Clustering& clustering() const { return clustering_; }
  const ClusterTracker& tracker() const { return tracker_; }
  const FusionCycleStats& stats() const { return stats_; }

 private:
  FusionGrid grid_;
  Clustering clustering_;
  ClusterTracker tracker_;
  FusionCycleStats stats_;
};

}  // namespace safetrack
