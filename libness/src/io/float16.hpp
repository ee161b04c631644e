// SPDX-License-Identifier: MIT
// IEEE 754 binary16 ("<f2", NumPy's float16) from float, rounding to nearest, ties to even, as
// NumPy's astype(np.float16) does: what `ness extract --as-half` stores (docs/extraction.md).
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>

namespace ness::io {

inline uint16_t FloatToHalf(float value) {
  uint32_t bits;
  std::memcpy(&bits, &value, sizeof bits);
  const uint16_t sign = static_cast<uint16_t>((bits >> 16) & 0x8000u);
  const uint32_t magnitude = bits & 0x7fffffffu;
  if (magnitude >= 0x7f800000u)  // infinity, or NaN (kept quiet)
    return sign | (magnitude > 0x7f800000u ? 0x7e00u : 0x7c00u);
  if (magnitude >= 0x47800000u) return sign | 0x7c00u;  // >= 2^16: infinity
  if (magnitude < 0x38800000u) {
    // Below 2^-14, the smallest normal: a multiple of 2^-24. The scaling is exact and
    // nearbyint rounds to nearest even; 1024 (a carry) is the smallest normal's encoding.
    float m;
    std::memcpy(&m, &magnitude, sizeof m);
    return sign | static_cast<uint16_t>(std::nearbyint(m * 16777216.0f));
  }
  uint32_t half = ((magnitude >> 23) - 112u) << 10 | ((magnitude & 0x7fffffu) >> 13);
  const uint32_t rest = magnitude & 0x1fffu;
  if (rest > 0x1000u || (rest == 0x1000u && (half & 1u))) ++half;  // may carry up to infinity
  return sign | static_cast<uint16_t>(half);
}

}  // namespace ness::io
