#pragma once
// Per-pixel temporal median of a series of depth frames taken while nothing moves: removes the
// frame-to-frame depth noise and the flicker of pixels at edges (a reading in some frames only).
#include <cstdint>
#include <span>

namespace safetrack::calibration {

/// `out[i]` = median of the valid (non-zero) readings of pixel i over `frames` (the lower middle
/// one for an even count), or 0 when fewer than `min_valid_fraction` of the frames have a reading
/// there. Every frame and `out` must have the same size.
/// @return false (out untouched) on an empty series or mismatched sizes.
bool temporal_median(std::span<const std::span<const std::uint16_t>> frames,
                     std::span<std::uint16_t> out, double min_valid_fraction = 0.5);

}  // namespace safetrack::calibration
