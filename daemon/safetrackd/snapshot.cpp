#include "snapshot.hpp"

#include <cstring>

namespace safetrack::daemon {

bool decode_snapshot(std::span<const std::byte> bytes, SnapshotView& out) {
  if (bytes.size() < sizeof(SnapshotHeader)) return false;
  std::memcpy(&out.header, bytes.data(), sizeof(SnapshotHeader));
  const SnapshotHeader& h = out.header;
  if (bytes.size() != snapshot_bytes(h.sensor_count, h.track_count, h.cell_count)) return false;
  const std::byte* p = bytes.data() + sizeof(SnapshotHeader);
  // The ring hands out 16-byte aligned slots and every part is a multiple of its alignment.
  out.sensors = {reinterpret_cast<const SensorSnapshot*>(p), h.sensor_count};
  p += h.sensor_count * sizeof(SensorSnapshot);
  out.tracks = {reinterpret_cast<const Track*>(p), h.track_count};
  p += h.track_count * sizeof(Track);
  out.cells = {reinterpret_cast<const GridCell*>(p), h.cell_count};
  return true;
}

}  // namespace safetrack::daemon
