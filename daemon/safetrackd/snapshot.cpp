#include "snapshot.hpp"

#include <cstring>

namespace safetrack::daemon {

bool decode_snapshot(std::span<const std::byte> bytes, const SnapshotLimits& limits,
                     SnapshotView& out) {
  if (bytes.size() < sizeof(SnapshotHeader)) return false;
  SnapshotHeader h;
  std::memcpy(&h, bytes.data(), sizeof(SnapshotHeader));
  if (h.sensor_count != limits.sensors || h.track_count > limits.max_tracks ||
      h.cell_count > limits.max_cells) {
    return false;
  }
  // The counts are bounded above, so this product cannot overflow.
  if (bytes.size() != snapshot_bytes(h.sensor_count, h.track_count, h.cell_count)) return false;
  const std::byte* p = bytes.data() + sizeof(SnapshotHeader);
  // The ring hands out 16-byte aligned slots and every part is a multiple of its alignment.
  const std::span<const SensorSnapshot> sensors{reinterpret_cast<const SensorSnapshot*>(p),
                                                h.sensor_count};
  p += h.sensor_count * sizeof(SensorSnapshot);
  const std::span<const Track> tracks{reinterpret_cast<const Track*>(p), h.track_count};
  p += h.track_count * sizeof(Track);
  const std::span<const GridCell> cells{reinterpret_cast<const GridCell*>(p), h.cell_count};
  for (const Track& t : tracks) {
    // 64-bit sum: two u32 fields cannot wrap it.
    if (std::uint64_t{t.footprint_first} + t.footprint_count > h.cell_count) return false;
  }
  out.header = h;
  out.sensors = sensors;
  out.tracks = tracks;
  out.cells = cells;
  return true;
}

namespace {

ipc::dds::TrackState to_dds(TrackState s) {
  switch (s) {
    case TrackState::kTentative:
      return ipc::dds::TrackState::kTentative;
    case TrackState::kConfirmed:
      return ipc::dds::TrackState::kConfirmed;
    case TrackState::kCoasting:
      return ipc::dds::TrackState::kCoasting;
  }
  return ipc::dds::TrackState::kTentative;
}

}  // namespace

ipc::dds::TrackData to_track_data(const Track& t, MonoTimeNs stamp_ns) {
  ipc::dds::TrackData d;
  d.id = t.id;
  d.x_m = t.x_m;
  d.y_m = t.y_m;
  d.vx_mps = t.vx_mps;
  d.vy_mps = t.vy_mps;
  d.covariance = t.covariance;
  d.is_moving = t.is_moving;
  d.height_min_m = t.min_z_m;
  d.height_max_m = t.max_z_m;
  d.sensor_mask = t.sensor_mask;
  d.age_s = 1e-9 * static_cast<double>(stamp_ns - t.first_seen_ns);
  d.state = to_dds(t.state);
  d.static_background = t.static_background;
  d.dynamic_candidate = t.dynamic_candidate;
  d.structure_id = t.structure_id;
  return d;
}

}  // namespace safetrack::daemon
