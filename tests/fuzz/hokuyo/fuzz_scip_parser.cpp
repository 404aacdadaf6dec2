// libFuzzer target: arbitrary bytes through the SCIP 2.0 reply framer and every parser.
// Checks memory safety (ASan/UBSan) and invariants: a parsed scan holds exactly the values its
// echo asks for, within the storage, and survives a re-encode/parse round trip unchanged.
//
// Input layout: byte 0 seeds how the rest is cut into reads (like TCP segments), the rest is
// the stream. Built as `fuzz_scip_parser` (clang, -DSAFETRACK_BUILD_FUZZ=ON) and replayed over
// corpus/ and crashes/ by `hokuyo_fuzz_replay` in the normal test run.
#include <array>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <span>
#include <vector>

#include "safetrack/drivers/hokuyo/reply_framer.hpp"
#include "safetrack/drivers/hokuyo/scan_conversion.hpp"
#include "safetrack/drivers/hokuyo/scip.hpp"
#include "safetrack/drivers/hokuyo/scip_reply.hpp"
#include "safetrack/drivers/hokuyo/scip_writer.hpp"

namespace {

using namespace safetrack::drivers::hokuyo;

void check(bool ok) {
  if (!ok) std::abort();
}

SensorParameters utm_parameters() {
  SensorParameters p;
  p.model.assign("UTM-30LX-EW");
  p.dmin_mm = 23;
  p.dmax_mm = 60000;
  p.ares = 1440;
  p.amin = 0;
  p.amax = 1080;
  p.afrt = 540;
  p.scan_rpm = 2400;
  return p;
}

struct Storage {
  std::array<std::uint32_t, kMaxSteps> ranges{};
  std::array<std::uint32_t, kMaxSteps> intensities{};
  std::array<std::uint32_t, kMaxSteps> ranges2{};
  std::array<std::uint32_t, kMaxSteps> intensities2{};
  std::array<float, kMaxSteps> ranges_m{};
  std::array<float, kMaxSteps> intensities_m{};
  std::vector<char> rewrite = std::vector<char>(32768);
};

void exercise(std::span<const std::byte> reply, Storage& s) {
  (void)parse_reply_header(reply);
  (void)parse_version_reply(reply);
  (void)parse_state_reply(reply);
  (void)parse_time_reply(reply);
  if (const auto pp = parse_parameters_reply(reply)) {
    check(pp->ares > 0 && pp->amax < pp->ares && pp->amin <= pp->afrt && pp->afrt <= pp->amax);
    (void)step_angle_rad(*pp, pp->amin);
  }
  // Small storage: must be refused, never overrun.
  (void)parse_scan_reply(reply, std::span<std::uint32_t>(s.ranges.data(), 3),
                         std::span<std::uint32_t>(s.intensities.data(), 1));
  const auto scan = parse_scan_reply(reply, s.ranges, s.intensities);
  if (!scan || !scan->has_data) return;
  const ScanRequest& r = scan->echo.request;
  const std::size_t n = value_count(r.start_step, r.end_step, r.cluster);
  check(scan->ranges_mm.size() == n && n <= kMaxSteps);
  check(has_intensity(r.command) ? scan->intensities.size() == n : scan->intensities.empty());
  ConversionCounters c;
  const auto lidar = to_lidar_scan(*scan, utm_parameters(), 0, s.ranges_m, s.intensities_m, c);
  check(lidar.ranges_m.size() == n);

  // Round trip: re-encode what was parsed and parse it again.
  auto echo = encode_command(r);
  if (!echo) return;
  std::string_view echo_text = echo->view();
  echo_text.remove_suffix(1);
  ReplyWriter w(s.rewrite);
  w.echo(echo_text).status(is_continuous(r.command) ? "99" : "00").timestamp(scan->timestamp_ms);
  w.data(scan->ranges_mm, scan->intensities, range_chars(r.command)).end();
  check(w.ok());
  const auto again =
      parse_scan_reply(std::as_bytes(std::span<const char>(w.view())), s.ranges2, s.intensities2);
  check(again.has_value() && again->has_data && again->ranges_mm.size() == n);
  for (std::size_t i = 0; i < n; ++i) {
    check(again->ranges_mm[i] == scan->ranges_mm[i]);
    if (has_intensity(r.command)) check(again->intensities[i] == scan->intensities[i]);
  }
  check(again->timestamp_ms == scan->timestamp_ms);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  static Storage storage;
  const std::span<const std::byte> all(reinterpret_cast<const std::byte*>(data), size);
  const unsigned seed = static_cast<unsigned>(data[0]);
  const std::span<const std::byte> stream = all.subspan(1);

  // The whole stream as one reply (no framer: truncated and trailing-data paths).
  exercise(stream, storage);

  // Through the framer in reads of 1..(seed + 1) * 7 bytes.
  ReplyFramer framer;
  std::size_t pos = 0;
  unsigned x = seed * 2654435761U + 1U;
  while (pos < stream.size()) {
    x = x * 1103515245U + 12345U;
    const std::size_t want = 1 + (x >> 16U) % ((seed + 1U) * 7U);
    std::span<const std::byte> piece = stream.subspan(pos, std::min(want, stream.size() - pos));
    pos += piece.size();
    while (!piece.empty()) {
      const std::size_t n = framer.feed(piece);
      piece = piece.subspan(n);
      while (const auto reply = framer.next()) {
        check(!reply->empty() && reply->size() <= ReplyFramer::kCapacity);
        exercise(*reply, storage);
      }
    }
  }
  return 0;
}
