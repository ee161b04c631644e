// SPDX-License-Identifier: MIT
// Device top-k selection (docs/algorithm.md section 3): one step (k, j) of a bitonic sorting
// network over the NMS candidate records, best first: score descending, then raster index ascending
// (the same strict total order as the host's SelectTopK, so the results are identical). The host
// pads the n records to a power of two with sentinels (score -INFINITY, index 0xffffffff) and runs
// every step, k = 2, 4, .., n, j = k / 2, .., 1; the first min(k, count) records are the top-k.
// rec: rec_gm[i] = (as_uint(S), y * width + x, as_uint(dx), as_uint(dy)), i < n.
// A work-item handles PAIRS consecutive compare-exchange pairs (no __local, no barriers).
#ifndef PAIRS
#define PAIRS 16
#endif

inline bool Better(uint4 a, uint4 b) {
  const float sa = as_float(a.x);
  const float sb = as_float(b.x);
  if (sa != sb) return sa > sb;
  return a.y < b.y;
}

__kernel void detector_bitonic_step(__global uint4* rec_gm,
                                    const uint half_n,
                                    const uint k,
                                    const uint j) {
  const uint first = get_global_id(0) * PAIRS;
  for (uint p = 0; p < PAIRS; ++p) {
    const uint i = first + p;
    if (i >= half_n) return;
    // The pair (lo, lo + j): lo has bit j clear.
    const uint lo = ((i & ~(j - 1u)) << 1) | (i & (j - 1u));
    const uint hi = lo | j;
    const bool best_first = (lo & k) == 0u;
    const uint4 a = rec_gm[lo];
    const uint4 b = rec_gm[hi];
    if (best_first ? Better(b, a) : Better(a, b)) {
      rec_gm[lo] = b;
      rec_gm[hi] = a;
    }
  }
}
