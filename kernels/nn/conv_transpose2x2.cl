// SPDX-License-Identifier: MIT
// Transposed convolution 2x2, stride 2 (U-Net up-sampling, docs/algorithm.md section 6), CPU
// profile: y[n][oc][2i+a][2j+b] = bias[oc] + sum_c x[n][c][i][j] * w[c][oc][a][b].
// Tensors: t[off + n*img + cb*plane + ((y+1)*PITCH(W) + x+1)*16 + l] (input H x W, output
// 2H x 2W). Packed forward weights wf[((ocb*C + c)*4 + a*2 + b)*16 + l], backward-data
// wb[((cb*OC + oc)*4 + a*2 + b)*16 + l]; weight gradients as row-split partials (weights.cl).
#include "nn/tensor.clh"

#ifndef OWBT
#define OWBT 4
#endif
#if OWBT < 1 || OWBT > 8
#error "OWBT must be in [1, 8]"
#endif
#ifndef OWBD
#define OWBD 8
#endif
#if OWBD < 1 || OWBD > 16
#error "OWBD must be in [1, 16]"
#endif
#ifndef ICBT
#define ICBT 4
#endif

// Row lengths and block planes of the input (H x W) and the output (2H x 2W).
typedef struct {
  int pitch, plane, opitch, oplane;
} ConvtPlanes;

inline ConvtPlanes convt_planes(int H, int W) {
  ConvtPlanes s;
  s.pitch = PITCH(W);
  s.plane = nn_plane(H, W);
  s.opitch = PITCH(2 * W);
  s.oplane = nn_plane(2 * H, 2 * W);
  return s;
}

// A work-item: OWBT input pixels of row i x 16 output channels x 4 taps.
// global: (ceil(W/OWBT), H, N*ocbs); H, W: input size.
__kernel void convt2x2_fwd(NN_CONV_FWD_PARAMS(w), const int ocbs, const int H, const int W) {
  const NnRowItem it = nn_row_item(OWBT, ocbs);
  const int ocb = it.block;
  if (it.x0 >= W || it.y >= H) return;
  const ConvtPlanes s = convt_planes(H, W);

  const REAL16 b = nn_block_bias(bias_gm + bias_off, bias_count, ocb);
  REAL16 acc_pm[OWBT][4];
#pragma unroll
  for (int q = 0; q < OWBT; ++q)
#pragma unroll
    for (int t = 0; t < 4; ++t) acc_pm[q][t] = b;

  __global const REAL* wp = w_gm + w_off + ocb * C * 4 * CB;
  __global const REAL* ip = NN_IMAGE(in, it.n) + nn_pixel(s.pitch, it.y, it.x0);
  for (int c = 0; c < C; ++c) {
    __global const REAL* p = ip + (c >> 4) * s.plane + (c & 15);
    REAL16 wv[4];
#pragma unroll
    for (int t = 0; t < 4; ++t) wv[t] = vload16(c * 4 + t, wp);
#pragma unroll
    for (int q = 0; q < OWBT; ++q) {
      const REAL16 r = (REAL16)(p[q * CB]);
#pragma unroll
      for (int t = 0; t < 4; ++t) acc_pm[q][t] = fma(r, wv[t], acc_pm[q][t]);
    }
  }
  __global REAL* op = NN_IMAGE(out, it.n) + ocb * s.oplane;
#pragma unroll
  for (int q = 0; q < OWBT; ++q) {
    if (it.x0 + q < W) {
#pragma unroll
      for (int t = 0; t < 4; ++t) {
        const int yy = 2 * it.y + t / 2;
        const int xx = 2 * (it.x0 + q) + t % 2;
        vstore16(acc_pm[q][t], (yy + 1) * s.opitch + xx + 1, op);
      }
    }
  }
}

// dx(n, cb, i, x0..x0+OWBD) (+)= sum_oc sum_ab dy[oc][2i+a][2j+b] * wb. global:
// (ceil(W/OWBD), H, N*cbs); H, W: the input (dx) size.
__kernel void convt2x2_bwd_data(NN_TENSOR_IN(dy),
                                const int OC,
                                NN_ARRAY_IN(w),
                                NN_TENSOR_OUT(dx),
                                const int cbs,
                                const int accumulate,
                                const int H,
                                const int W) {
  const NnRowItem it = nn_row_item(OWBD, cbs);
  const int cb = it.block;
  if (it.x0 >= W || it.y >= H) return;
  const ConvtPlanes s = convt_planes(H, W);
  int col_pm[OWBD];
#pragma unroll
  for (int q = 0; q < OWBD; ++q) col_pm[q] = 2 * min(it.x0 + q, W - 1) + 1;

  REAL16 acc_pm[OWBD];
#pragma unroll
  for (int q = 0; q < OWBD; ++q) acc_pm[q] = (REAL16)(0);
  __global const REAL* wp = w_gm + w_off + cb * OC * 4 * CB;
  __global const REAL* dp0 = NN_IMAGE(dy, it.n);
  for (int oc = 0; oc < OC; ++oc) {
    __global const REAL* dp = dp0 + (oc >> 4) * s.oplane + (oc & 15);
#pragma unroll
    for (int a = 0; a < 2; ++a) {
      __global const REAL* row = dp + (2 * it.y + a + 1) * s.opitch * CB;
#pragma unroll
      for (int bb = 0; bb < 2; ++bb) {
        const REAL16 wv = vload16(oc * 4 + a * 2 + bb, wp);
#pragma unroll
        for (int q = 0; q < OWBD; ++q)
          acc_pm[q] = fma((REAL16)(row[(col_pm[q] + bb) * CB]), wv, acc_pm[q]);
      }
    }
  }
  __global REAL* op = NN_IMAGE(dx, it.n) + cb * s.plane + nn_pixel(s.pitch, it.y, it.x0);
  NN_STORE_PIXELS(acc_pm, OWBD, W - it.x0, accumulate, op);
}

// Partials of dw[c][oc][a][b] over a chunk of input rows r = n*H + i: a work-item owns ICBT
// input channels x 4 taps x 16 output channels. part[((chunk*ocbs + ocb)*Cp + c)*4 + t][16],
// bias partials at bpart[(chunk*ocbs + ocb)*16 + l]. global: (ceil(C/ICBT)*ocbs, chunks).
__kernel void convt2x2_bwd_weights_partial(NN_WEIGHT_PARTIAL_PARAMS) {
  const NnPartialItem w = nn_partial_item(C, ICBT, rows_per_chunk, N * H);
  const int g = w.g;
  const ConvtPlanes s = convt_planes(H, W);
  REAL16 acc_pm[ICBT][4];
  NN_ZERO_2D(acc_pm, ICBT, 4);
  REAL16 bacc = (REAL16)(0);
  for (int r = w.rows.x; r < w.rows.y; ++r) {
    const int n = r / H;
    const int i = r % H;
    __global const REAL* xp = NN_IMAGE(x, n) + nn_pixel(s.pitch, i, 0);
    __global const REAL* dp = NN_IMAGE(dy, n) + w.ocb * s.oplane;
    for (int j = 0; j < W; ++j) {
      REAL16 d[4];
#pragma unroll
      for (int t = 0; t < 4; ++t)
        d[t] = vload16((2 * i + t / 2 + 1) * s.opitch + 2 * j + t % 2 + 1, dp);
      bacc += d[0] + d[1] + d[2] + d[3];
#pragma unroll
      for (int k = 0; k < ICBT; ++k) {
        const int c = g * ICBT + k;
        const REAL16 v = (REAL16)(xp[(c >> 4) * s.plane + j * CB + (c & 15)]);
#pragma unroll
        for (int t = 0; t < 4; ++t) acc_pm[k][t] = fma(v, d[t], acc_pm[k][t]);
      }
    }
  }
  NN_STORE_WEIGHT_PARTIALS(acc_pm, bacc, ICBT, 4, g, w.groups * ICBT, w.chunk, ocbs, w.ocb);
}
