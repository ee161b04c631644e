// SPDX-License-Identifier: MIT
// Non-maximum suppression, thresholding, border masking and the sub-pixel Newton step
// (docs/algorithm.md sections 3 and 4). Pixel p = (x, y) is a candidate when
// border <= x < width - border, border <= y < height - border, S(p) > threshold and p is the first
// maximum in raster order of its (2 NMS_RADIUS + 1)^2 window (max-pooling with indices):
// S(p) > S(q) for every earlier q of the window and S(p) >= S(q) for every later q. Outside the
// image S = -INFINITY (the padding).
// score: [(y + NMS_RADIUS) * score_pitch + (x + NMS_RADIUS)] (detector/score.cl).
// out:   cand_gm[i] = (as_uint(S), y * width + x, as_uint(dx), as_uint(dy)) for i < *count_gm, in
//        an order that depends on scheduling (the host sorts). dx, dy: the unbounded Newton offset
//        -H^-1 g on S (S = 0 outside the image), taken only at a maximum of the quadratic model
//        (dxx < 0, det H > 0) with det H > min_det (absolute; the authors use 1e-3) and
//        det H > min_rel_det * S(p)^2 (scale-free: H scales with S); else 0 (docs/algorithm.md,
//        "Sub-pixel localisation").
// A work-item covers 16 columns x ROWS rows and reserves output slots with one atomic per
// STAGE candidates.
#include "detector/detector_layout.clh"

#ifndef NMS_RADIUS
#define NMS_RADIUS 2
#endif
#ifndef ROWS
#define ROWS 32
#endif
#ifndef STAGE
#define STAGE 32
#endif
#define NMS_TAPS (2 * NMS_RADIUS + 1)

// NaN counts as -INFINITY (as fmax ignores a NaN operand), so that Max2 needs no NaN test.
inline vf16 LoadNoNan(__global const float* p) {
  const vf16 v = vload16(0, p);
  return select(v, (vf16)(-INFINITY), isnan(v));
}

// The larger of two non-NaN vectors: a compare and a blend (fmax's NaN handling made every
// step of the window maximum a four-instruction dependency chain).
inline vf16 Max2(vf16 a, vf16 b) { return select(a, b, isgreater(b, a)); }

// The maximum of row p over the columns [LO, HI] relative to the 16 lanes (-INFINITY for an
// empty range), as two interleaved chains. The bounds are compile-time constants in each of
// the three functions below, so that the loop unrolls in each.
#define NMS_ROW_MAX(LO, HI)                                    \
  vf16 a = (vf16)(-INFINITY), b = (vf16)(-INFINITY);           \
  _Pragma("unroll") for (int dx = (LO); dx <= (HI); dx += 2) { \
    a = Max2(a, LoadNoNan(p + dx));                            \
    if (dx + 1 <= (HI)) b = Max2(b, LoadNoNan(p + dx + 1));    \
  }                                                            \
  return Max2(a, b);

inline vf16 RowMaxWindow(__global const float* p) { NMS_ROW_MAX(-NMS_RADIUS, NMS_RADIUS) }
inline vf16 RowMaxBefore(__global const float* p) { NMS_ROW_MAX(-NMS_RADIUS, -1) }
inline vf16 RowMaxAfter(__global const float* p) { NMS_ROW_MAX(1, NMS_RADIUS) }

inline float ScoreOrZero(__global const float* s, int pitch, int x, int y, int width, int height) {
  return (x >= 0 && x < width && y >= 0 && y < height) ? s[y * pitch + x] : 0.0f;
}

// The Newton offset at (x, y); (0, 0) when the Hessian test fails.
inline float2 SubpixelOffset(__global const float* s,
                             int pitch,
                             int x,
                             int y,
                             int width,
                             int height,
                             float min_det,
                             float min_rel_det) {
  float v[3][3];
  if (x >= 1 && y >= 1 && x + 1 < width && y + 1 < height) {  // every candidate of border >= 1
    for (int j = 0; j < 3; ++j)
      for (int i = 0; i < 3; ++i) v[j][i] = s[(y + j - 1) * pitch + x + i - 1];
  } else {
    for (int j = 0; j < 3; ++j)
      for (int i = 0; i < 3; ++i)
        v[j][i] = ScoreOrZero(s, pitch, x + i - 1, y + j - 1, width, height);
  }
  const float gx = 0.5f * (v[1][2] - v[1][0]);
  const float gy = 0.5f * (v[2][1] - v[0][1]);
  const float dxx = v[1][2] - 2.0f * v[1][1] + v[1][0];
  const float dyy = v[2][1] - 2.0f * v[1][1] + v[0][1];
  const float dxy = 0.25f * (v[0][0] - v[0][2] - v[2][0] + v[2][2]);
  const float det = dxx * dyy - dxy * dxy;
  const float centre = v[1][1];
  if (!(dxx < 0.0f && det > 0.0f && det > min_det && det > min_rel_det * centre * centre))
    return (float2)(0.0f, 0.0f);
  return (float2)(-(dyy * gx - dxy * gy) / det, -(dxx * gy - dxy * gx) / det);
}

inline void Flush(
    uint4* stage, int n, __global uint4* cand_gm, __global uint* count_gm, uint capacity) {
  if (n == 0) return;
  const uint base = atomic_add(count_gm, (uint)n);
  for (int i = 0; i < n; ++i)
    if (base + i < capacity) cand_gm[base + i] = stage[i];
}

__kernel void detector_nms(__global const float* score_gm,
                           const int score_pitch,
                           const int width,
                           const int height,
                           const int border,
                           const float threshold,
                           __global uint4* cand_gm,
                           __global uint* count_gm,
                           const uint capacity,
                           const float min_det,
                           const float min_rel_det) {
  const int x0 = get_global_id(0) * DETECTOR_COLS;
  const int y0 = max((int)get_global_id(1) * ROWS, border);
  const int y1 = min((int)get_global_id(1) * ROWS + ROWS, height - border);
  if (x0 >= width - border || y0 >= y1) return;
  const vf16 xs = DetectorLanes(x0);
  const int16 colmask = isgreaterequal(xs, (vf16)border) & isless(xs, (vf16)(width - border));
  __global const float* s0 = score_gm + NMS_RADIUS * score_pitch + NMS_RADIUS;  // (0, 0)
  __global const float* s = s0 + x0;

  // hm[i] = horizontal window maximum of row y - NMS_RADIUS + i.
  vf16 hm[NMS_TAPS];
#pragma unroll
  for (int i = 0; i < NMS_TAPS - 1; ++i)
    hm[i] = RowMaxWindow(s + (y0 - NMS_RADIUS + i) * score_pitch);
  uint4 stage[STAGE];
  int n = 0;
  for (int y = y0; y < y1; ++y) {
    hm[NMS_TAPS - 1] = RowMaxWindow(s + (y + NMS_RADIUS) * score_pitch);
    __global const float* row = s + y * score_pitch;
    const vf16 c = vload16(0, row);
    vf16 earlier = RowMaxBefore(row);
    vf16 later = RowMaxAfter(row);
#pragma unroll
    for (int i = 0; i < NMS_RADIUS; ++i) {
      earlier = Max2(earlier, hm[i]);
      later = Max2(later, hm[NMS_RADIUS + 1 + i]);
    }
    const int16 keep =
        isgreater(c, earlier) & isgreaterequal(c, later) & isgreater(c, (vf16)threshold) & colmask;
    if (any(keep)) {
      int k[DETECTOR_COLS];
      float v[DETECTOR_COLS];
      vstore16(keep, 0, k);
      vstore16(c, 0, v);
      for (int l = 0; l < DETECTOR_COLS; ++l) {
        if (!k[l]) continue;
        const int x = x0 + l;
        const float2 off =
            SubpixelOffset(s0, score_pitch, x, y, width, height, min_det, min_rel_det);
        stage[n++] = (uint4)(as_uint(v[l]), (uint)(y * width + x), as_uint(off.x), as_uint(off.y));
        if (n == STAGE) {
          Flush(stage, n, cand_gm, count_gm, capacity);
          n = 0;
        }
      }
    }
#pragma unroll
    for (int i = 0; i < NMS_TAPS - 1; ++i) hm[i] = hm[i + 1];
  }
  Flush(stage, n, cand_gm, count_gm, capacity);
}
