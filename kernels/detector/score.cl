// SPDX-License-Identifier: MIT
// Base-detector score maps (docs/algorithm.md section 2), selected by KIND:
//   0 Shi-Tomasi: smallest eigenvalue of the Gaussian-windowed structure tensor [[A, B], [B, C]].
//   1 Harris:     (A C - B^2) - harris_k (A + C)^2.
//   2 DoH:        Ixx Iyy - Ixy^2 (determinant of the Hessian; blobs are positive maxima).
//   3 LoG:        |Ixx + Iyy| (magnitude of the Laplacian; dark and bright blobs).
// Ix = Dx * grey, Iy = Dy * grey (cross-correlation, zero padding),
// Dx = [[-.5, 0, .5], [-1, 0, 1], [-.5, 0, .5]], Dy = Dx^T. A, B, C = 3x3 Gaussian window
// (covariance 2, normalised) of Ix^2, IxIy, Iy^2, with the products taken as 0 outside the image.
// Ixx = Dx * Ix, Iyy = Dy * Iy, Ixy = Dy * Ix, with Ix, Iy taken as 0 outside the image (zero
// padding of the intermediate).
// grey:  [(y + 2) * grey_pitch + (x + 2)], zero outside the image (detector/grey.cl).
// score: [(y + score_pad) * score_pitch + (x + score_pad)]; this kernel writes rows [0, height),
//        columns [0, RoundUp(width, 16)), -INFINITY at x >= width. A work-item: 16 columns x ROWS.
#include "detector/detector_layout.clh"

#ifndef KIND
#define KIND 0
#endif
#ifndef ROWS
#define ROWS 32
#endif
#if KIND < 0 || KIND > 3
#error "KIND must be 0 (Shi-Tomasi), 1 (Harris), 2 (DoH) or 3 (LoG)"
#endif

// 1-D factors of the 3x3 Gaussian window exp(-(u^2 + v^2) / 4) / Z: w(0) = 1 / (1 + 2 e),
// w(+-1) = e / (1 + 2 e), e = exp(-1/4); their outer product is the normalised 3x3 window.
#define GAUSS_W0 0.39099131515943186f
#define GAUSS_W1 0.304504342420284f

typedef struct {
  vf16 m, c, p;  // at column shifts -1, 0, +1
} Trio;

// Horizontal passes over one grey row: d = g(x+1) - g(x-1), s = .5 g(x-1) + g(x) + .5 g(x+1), at
// the three column shifts.
inline void RowPasses(__global const float* p, Trio* d, Trio* s) {
  const vf16 a = vload16(0, p - 2);
  const vf16 b = vload16(0, p - 1);
  const vf16 c = vload16(0, p);
  const vf16 e = vload16(0, p + 1);
  const vf16 f = vload16(0, p + 2);
  d->m = c - a;
  d->c = e - b;
  d->p = f - c;
  s->m = fma(0.5f, a + c, b);
  s->c = fma(0.5f, b + e, c);
  s->p = fma(0.5f, c + f, e);
}

inline Trio Mul(Trio a, Trio b) {
  Trio r;
  r.m = a.m * b.m;
  r.c = a.c * b.c;
  r.p = a.p * b.p;
  return r;
}

// Horizontal Gaussian of a Trio: w1 (m + p) + w0 c.
inline vf16 GaussH(Trio t) { return fma(GAUSS_W1, t.m + t.p, GAUSS_W0 * t.c); }

__kernel void detector_score(__global const float* grey_gm,
                             const int grey_pitch,
                             __global float* score_gm,
                             const int score_pitch,
                             const int score_pad,
                             const int width,
                             const int height,
                             const float harris_k) {
  const int x0 = get_global_id(0) * DETECTOR_COLS;
  const int y0 = get_global_id(1) * ROWS;
  if (x0 >= width || y0 >= height) return;
  const int y1 = min(y0 + ROWS, height);
  const vf16 xs = DetectorLanes(x0);
  const vf16 zero = (vf16)(0.0f);
  const vf16 one = (vf16)(1.0f);
  // Column validity of the three shifts (products / derivatives are 0 outside the image).
  Trio colmask;
  colmask.m = select(zero, one, isgreaterequal(xs, one) & isless(xs - one, (vf16)width));
  colmask.c = select(zero, one, isless(xs, (vf16)width));
  colmask.p = select(zero, one, isless(xs + one, (vf16)width));
  __global const float* g =
      grey_gm + (size_t)DETECTOR_GREY_PAD * grey_pitch + DETECTOR_GREY_PAD + x0;

  // Row passes of grey rows r-1 (prev) and r (cur); row r+1 is loaded in the loop.
  Trio d_prev, s_prev, d_cur, s_cur, d_next, s_next;
  RowPasses(g + (y0 - 2) * grey_pitch, &d_prev, &s_prev);
  RowPasses(g + (y0 - 1) * grey_pitch, &d_cur, &s_cur);
#if KIND <= 1
  vf16 hxx_2 = zero, hxy_2 = zero, hyy_2 = zero;  // horizontal Gaussian of products, row r-2
  vf16 hxx_1 = zero, hxy_1 = zero, hyy_1 = zero;  // row r-1
#else
  Trio ix_2, iy_2, ix_1, iy_1;  // first derivatives at rows r-2, r-1
  ix_2.m = ix_2.c = ix_2.p = iy_2.m = iy_2.c = iy_2.p = zero;
  ix_1 = ix_2;
  iy_1 = iy_2;
#endif
  // r runs over the rows of first derivatives needed: y0 - 1 .. y1.
  for (int r = y0 - 1; r <= y1; ++r) {
    RowPasses(g + (r + 1) * grey_pitch, &d_next, &s_next);
    const float rowmask = (r >= 0 && r < height) ? 1.0f : 0.0f;
    Trio ix, iy;
    ix.m = (fma(0.5f, d_prev.m + d_next.m, d_cur.m)) * (colmask.m * rowmask);
    ix.c = (fma(0.5f, d_prev.c + d_next.c, d_cur.c)) * (colmask.c * rowmask);
    ix.p = (fma(0.5f, d_prev.p + d_next.p, d_cur.p)) * (colmask.p * rowmask);
    iy.m = (s_next.m - s_prev.m) * (colmask.m * rowmask);
    iy.c = (s_next.c - s_prev.c) * (colmask.c * rowmask);
    iy.p = (s_next.p - s_prev.p) * (colmask.p * rowmask);
#if KIND <= 1
    const vf16 hxx = GaussH(Mul(ix, ix));
    const vf16 hxy = GaussH(Mul(ix, iy));
    const vf16 hyy = GaussH(Mul(iy, iy));
#endif
    if (r >= y0 + 1) {
      const int o = r - 1;  // output row
#if KIND <= 1
      const vf16 a = fma(GAUSS_W1, hxx_2 + hxx, GAUSS_W0 * hxx_1);
      const vf16 b = fma(GAUSS_W1, hxy_2 + hxy, GAUSS_W0 * hxy_1);
      const vf16 c = fma(GAUSS_W1, hyy_2 + hyy, GAUSS_W0 * hyy_1);
      const vf16 tr = a + c;
      const vf16 det = a * c - b * b;
#if KIND == 0
      // tr^2 - 4 det, written as (a - c)^2 + 4 b^2 (the same number, without cancellation).
      const vf16 amc = a - c;
      const vf16 disc = fmax(fma(amc, amc, 4.0f * b * b), zero);
      vf16 s = 0.5f * (tr - sqrt(disc));
#else
      vf16 s = det - harris_k * tr * tr;
#endif
#else
      // Second derivatives at row o = r - 1 from first derivatives at rows o - 1, o, o + 1.
      const vf16 ixx = fma(0.5f, (ix_2.p - ix_2.m) + (ix.p - ix.m), ix_1.p - ix_1.m);
      const vf16 iyy = fma(0.5f, (iy.m - iy_2.m) + (iy.p - iy_2.p), iy.c - iy_2.c);
      const vf16 ixy = fma(0.5f, (ix.m - ix_2.m) + (ix.p - ix_2.p), ix.c - ix_2.c);
#if KIND == 2
      vf16 s = ixx * iyy - ixy * ixy;
#else
      vf16 s = fabs(ixx + iyy);
#endif
#endif
      s = select(s, (vf16)(-INFINITY), isgreaterequal(xs, (vf16)width));
      vstore16(s, 0, score_gm + (size_t)(o + score_pad) * score_pitch + score_pad + x0);
    }
#if KIND <= 1
    hxx_2 = hxx_1;
    hxy_2 = hxy_1;
    hyy_2 = hyy_1;
    hxx_1 = hxx;
    hxy_1 = hxy;
    hyy_1 = hyy;
#else
    ix_2 = ix_1;
    iy_2 = iy_1;
    ix_1 = ix;
    iy_1 = iy;
#endif
    d_prev = d_cur;
    s_prev = s_cur;
    d_cur = d_next;
    s_cur = s_next;
  }
}
