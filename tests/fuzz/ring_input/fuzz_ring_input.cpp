// Fuzz target of what the daemon accepts from its rings (daemon/safetrackd): check_batch on a
// sensor batch and decode_snapshot on a fusion snapshot, both untrusted bytes (issue 15).
//
// Properties:
//  - never a crash, never a read outside the bytes (ASan: every accepted view is read whole);
//  - an accepted batch has the expected sensor index and kind, at most max_points points, a byte
//    count of exactly batch_bytes(point_count), a rising sequence (or 1) and only finite points;
//  - an accepted snapshot has the expected sensor count, counts within the limits, and every
//    track's footprint range inside the cells it carries.
//
// Input: byte 0 = mode. Bit 0: 0 batch, 1 snapshot. Bit 1: build the thing from the input's
// counts with the matching byte count (reaches the field checks) instead of taking the raw bytes.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>
#include <vector>

#include "batch_check.hpp"
#include "fuzz_check.hpp"
#include "fuzz_reader.hpp"
#include "snapshot.hpp"

namespace {

using safetrack::BatchHeader;
using safetrack::ObstaclePoint;
using safetrack::fuzz::Reader;
namespace d = safetrack::daemon;

constexpr std::size_t kMaxPoints = 64;
constexpr d::SnapshotLimits kLimits{2, 8, 64};

/// The rest of the input, at most `bytes` long, copied into 16-byte aligned memory (as a ring
/// slot).
std::vector<std::max_align_t> aligned_copy(Reader& in, std::size_t bytes, std::size_t& got) {
  std::vector<std::max_align_t> buffer(bytes / sizeof(std::max_align_t) + 1);
  auto* out = reinterpret_cast<std::uint8_t*>(buffer.data());
  got = 0;
  while (got < bytes && !in.done()) out[got++] = in.byte();
  return buffer;
}

void fuzz_batch(Reader& in, bool build) {
  d::BatchExpectation expected{1, safetrack::SensorKind::kLidar2D, kMaxPoints, 0};
  expected.last_sequence = in.value<std::uint8_t>();
  std::size_t got = 0;
  std::vector<std::max_align_t> buffer;
  std::size_t size = 0;
  if (build) {
    const std::uint32_t points = in.byte() % (kMaxPoints + 2);
    size = safetrack::batch_bytes(points);
    buffer = aligned_copy(in, size, got);
    BatchHeader h;
    auto* raw = reinterpret_cast<std::byte*>(buffer.data());
    std::memcpy(&h, raw, std::min(got, sizeof h));
    h.point_count = points;
    std::memcpy(raw, &h, sizeof h);  // the buffer holds at least a header
  } else {
    buffer = aligned_copy(in, safetrack::batch_bytes(kMaxPoints + 2), got);
    size = got;
  }
  const std::span<const std::byte> bytes(reinterpret_cast<const std::byte*>(buffer.data()), size);
  BatchHeader h;
  if (d::check_batch(bytes, expected, h) != d::BatchDefect::kNone) return;
  SAFETRACK_FUZZ_CHECK(h.sensor_index == expected.sensor_index);
  SAFETRACK_FUZZ_CHECK(h.kind == expected.kind);
  SAFETRACK_FUZZ_CHECK(h.point_count <= kMaxPoints);
  SAFETRACK_FUZZ_CHECK(bytes.size() == safetrack::batch_bytes(h.point_count));
  SAFETRACK_FUZZ_CHECK(h.sequence > expected.last_sequence || h.sequence == 1);
  SAFETRACK_FUZZ_CHECK(!(h.close_range_m < 0.0F));
  for (std::uint32_t i = 0; i < h.point_count; ++i) {
    ObstaclePoint p;
    std::memcpy(&p, bytes.data() + sizeof h + i * sizeof p, sizeof p);
    SAFETRACK_FUZZ_CHECK(std::isfinite(p.x_m) && std::isfinite(p.y_m) && std::isfinite(p.z_m));
  }
}

void fuzz_snapshot(Reader& in, bool build) {
  std::size_t got = 0;
  std::vector<std::max_align_t> buffer;
  std::size_t size = 0;
  if (build) {
    d::SnapshotHeader h;
    h.sensor_count = in.byte() % (kLimits.sensors + 2);
    h.track_count = in.byte() % (kLimits.max_tracks + 2);
    h.cell_count = in.byte() % (kLimits.max_cells + 2);
    size = d::snapshot_bytes(h.sensor_count, h.track_count, h.cell_count);
    buffer = aligned_copy(in, size, got);
    std::memcpy(reinterpret_cast<std::byte*>(buffer.data()), &h, sizeof h);
    // Footprint ranges from the input (each track: first, count as two bytes, often in range).
    auto* tracks = reinterpret_cast<std::byte*>(buffer.data()) + sizeof h +
                   h.sensor_count * sizeof(d::SensorSnapshot);
    for (std::uint32_t t = 0; t < h.track_count; ++t) {
      safetrack::Track track;
      track.footprint_first = in.byte();
      track.footprint_count = in.byte() % 2 == 0 ? in.byte() : in.value<std::uint32_t>();
      std::memcpy(tracks + t * sizeof track, &track, sizeof track);
    }
  } else {
    buffer = aligned_copy(in, d::snapshot_bytes(kLimits.sensors + 1, 2, 4), got);
    size = got;
  }
  d::SnapshotView view;
  const std::span<const std::byte> bytes(reinterpret_cast<const std::byte*>(buffer.data()), size);
  if (!d::decode_snapshot(bytes, kLimits, view)) return;
  SAFETRACK_FUZZ_CHECK(view.sensors.size() == kLimits.sensors);
  SAFETRACK_FUZZ_CHECK(view.tracks.size() <= kLimits.max_tracks);
  SAFETRACK_FUZZ_CHECK(view.cells.size() <= kLimits.max_cells);
  std::uint64_t touched = 0;
  for (const safetrack::Track& t : view.tracks) {
    SAFETRACK_FUZZ_CHECK(std::uint64_t{t.footprint_first} + t.footprint_count <= view.cells.size());
    for (std::uint32_t k = 0; k < t.footprint_count; ++k) {
      touched += static_cast<std::uint64_t>(view.cells[t.footprint_first + k].ix);
    }
  }
  for (const d::SensorSnapshot& s : view.sensors) touched += s.batches;
  (void)touched;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  Reader in(data, size);
  const std::uint8_t mode = in.byte();
  if ((mode & 1) == 0) {
    fuzz_batch(in, (mode & 2) != 0);
  } else {
    fuzz_snapshot(in, (mode & 2) != 0);
  }
  return 0;
}
