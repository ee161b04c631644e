// SPDX-License-Identifier: MIT
// Transposed convolution 2x2, stride 2 (U-Net up-sampling, docs/algorithm.md section 6), CPU
// profile: y[n][oc][2i+a][2j+b] = bias[oc] + sum_c x[n][c][i][j] * w[c][oc][a][b].
// Tensors: t[off + n*img + cb*plane + ((y+1)*PITCH(W) + x+1)*16 + l] (input H x W, output
// 2H x 2W). Packed forward weights wf[((ocb*C + c)*4 + a*2 + b)*16 + l], backward-data
// wb[((cb*OC + oc)*4 + a*2 + b)*16 + l]; weight gradients as row-split partials (weights.cl).
#include "nn/real.clh"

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

// A work-item: OWBT input pixels of row i x 16 output channels x 4 taps.
// global: (ceil(W/OWBT), H, N*ocbs); H, W: input size.
__kernel void convt2x2_fwd(__global const REAL* in_gm,
                           const int in_off,
                           const int in_img,
                           const int C,
                           __global const REAL* w_gm,
                           const int w_off,
                           __global const REAL* bias_gm,
                           const int bias_off,
                           const int OC,
                           __global REAL* out_gm,
                           const int out_off,
                           const int out_img,
                           const int ocbs,
                           const int H,
                           const int W) {
  const int x0 = get_global_id(0) * OWBT;
  const int i = get_global_id(1);
  const int n = get_global_id(2) / ocbs;
  const int ocb = get_global_id(2) % ocbs;
  if (x0 >= W || i >= H) return;
  const int pitch = PITCH(W);
  const int plane = (H + 2) * pitch * CB;
  const int opitch = PITCH(2 * W);
  const int oplane = (2 * H + 2) * opitch * CB;

  REAL bias_pm[CB];
  for (int l = 0; l < CB; ++l) {
    const int oc = ocb * CB + l;
    bias_pm[l] = oc < OC ? bias_gm[bias_off + oc] : (REAL)0;
  }
  const REAL16 b = vload16(0, bias_pm);
  REAL16 acc_pm[OWBT][4];
#pragma unroll
  for (int q = 0; q < OWBT; ++q)
#pragma unroll
    for (int t = 0; t < 4; ++t) acc_pm[q][t] = b;

  __global const REAL* wp = w_gm + w_off + ocb * C * 4 * CB;
  __global const REAL* ip = in_gm + in_off + n * in_img + ((i + 1) * pitch + x0 + 1) * CB;
  for (int c = 0; c < C; ++c) {
    __global const REAL* p = ip + (c >> 4) * plane + (c & 15);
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
  __global REAL* op = out_gm + out_off + n * out_img + ocb * oplane;
#pragma unroll
  for (int q = 0; q < OWBT; ++q) {
    if (x0 + q < W) {
#pragma unroll
      for (int t = 0; t < 4; ++t) {
        const int yy = 2 * i + t / 2;
        const int xx = 2 * (x0 + q) + t % 2;
        vstore16(acc_pm[q][t], (yy + 1) * opitch + xx + 1, op);
      }
    }
  }
}

// dx(n, cb, i, x0..x0+OWBD) (+)= sum_oc sum_ab dy[oc][2i+a][2j+b] * wb. global:
// (ceil(W/OWBD), H, N*cbs); H, W: the input (dx) size.
__kernel void convt2x2_bwd_data(__global const REAL* dy_gm,
                                const int dy_off,
                                const int dy_img,
                                const int OC,
                                __global const REAL* w_gm,
                                const int w_off,
                                __global REAL* dx_gm,
                                const int dx_off,
                                const int dx_img,
                                const int cbs,
                                const int accumulate,
                                const int H,
                                const int W) {
  const int x0 = get_global_id(0) * OWBD;
  const int i = get_global_id(1);
  const int n = get_global_id(2) / cbs;
  const int cb = get_global_id(2) % cbs;
  if (x0 >= W || i >= H) return;
  const int pitch = PITCH(W);
  const int plane = (H + 2) * pitch * CB;
  const int opitch = PITCH(2 * W);
  const int oplane = (2 * H + 2) * opitch * CB;
  int col_pm[OWBD];
#pragma unroll
  for (int q = 0; q < OWBD; ++q) col_pm[q] = 2 * min(x0 + q, W - 1) + 1;

  REAL16 acc_pm[OWBD];
#pragma unroll
  for (int q = 0; q < OWBD; ++q) acc_pm[q] = (REAL16)(0);
  __global const REAL* wp = w_gm + w_off + cb * OC * 4 * CB;
  __global const REAL* dp0 = dy_gm + dy_off + n * dy_img;
  for (int oc = 0; oc < OC; ++oc) {
    __global const REAL* dp = dp0 + (oc >> 4) * oplane + (oc & 15);
#pragma unroll
    for (int a = 0; a < 2; ++a) {
      __global const REAL* row = dp + (2 * i + a + 1) * opitch * CB;
#pragma unroll
      for (int bb = 0; bb < 2; ++bb) {
        const REAL16 wv = vload16(oc * 4 + a * 2 + bb, wp);
#pragma unroll
        for (int q = 0; q < OWBD; ++q)
          acc_pm[q] = fma((REAL16)(row[(col_pm[q] + bb) * CB]), wv, acc_pm[q]);
      }
    }
  }
  __global REAL* op = dx_gm + dx_off + n * dx_img + cb * plane + ((i + 1) * pitch + x0 + 1) * CB;
#pragma unroll
  for (int q = 0; q < OWBD; ++q) {
    if (x0 + q < W) {
      REAL16 v = acc_pm[q];
      if (accumulate) v += vload16(q, op);
      vstore16(v, q, op);
    }
  }
}

// Partials of dw[c][oc][a][b] over a chunk of input rows r = n*H + i: a work-item owns ICBT
// input channels x 4 taps x 16 output channels. part[((chunk*ocbs + ocb)*Cp + c)*4 + t][16],
// bias partials at bpart[(chunk*ocbs + ocb)*16 + l]. global: (ceil(C/ICBT)*ocbs, chunks).
__kernel void convt2x2_bwd_weights_partial(__global const REAL* x_gm,
                                           const int x_off,
                                           const int x_img,
                                           const int C,
                                           __global const REAL* dy_gm,
                                           const int dy_off,
                                           const int dy_img,
                                           const int ocbs,
                                           const int N,
                                           const int H,
                                           const int W,
                                           const int rows_per_chunk,
                                           __global REAL* part_gm,
                                           const int part_off,
                                           const int bpart_off) {
  const int groups = (C + ICBT - 1) / ICBT;
  const int g = get_global_id(0) % groups;
  const int ocb = get_global_id(0) / groups;
  const int chunk = get_global_id(1);
  const int pitch = PITCH(W);
  const int plane = (H + 2) * pitch * CB;
  const int opitch = PITCH(2 * W);
  const int oplane = (2 * H + 2) * opitch * CB;
  const int r0 = chunk * rows_per_chunk;
  const int r1 = min(r0 + rows_per_chunk, N * H);
  REAL16 acc_pm[ICBT][4];
#pragma unroll
  for (int k = 0; k < ICBT; ++k)
#pragma unroll
    for (int t = 0; t < 4; ++t) acc_pm[k][t] = (REAL16)(0);
  REAL16 bacc = (REAL16)(0);
  for (int r = r0; r < r1; ++r) {
    const int n = r / H;
    const int i = r % H;
    __global const REAL* xp = x_gm + x_off + n * x_img + ((i + 1) * pitch + 1) * CB;
    __global const REAL* dp = dy_gm + dy_off + n * dy_img + ocb * oplane;
    for (int j = 0; j < W; ++j) {
      REAL16 d[4];
#pragma unroll
      for (int t = 0; t < 4; ++t)
        d[t] = vload16((2 * i + t / 2 + 1) * opitch + 2 * j + t % 2 + 1, dp);
      bacc += d[0] + d[1] + d[2] + d[3];
#pragma unroll
      for (int k = 0; k < ICBT; ++k) {
        const int c = g * ICBT + k;
        const REAL16 v = (REAL16)(xp[(c >> 4) * plane + j * CB + (c & 15)]);
#pragma unroll
        for (int t = 0; t < 4; ++t) acc_pm[k][t] = fma(v, d[t], acc_pm[k][t]);
      }
    }
  }
  const int cp = groups * ICBT;
#pragma unroll
  for (int k = 0; k < ICBT; ++k) {
    __global REAL* out = part_gm + part_off + (((chunk * ocbs + ocb) * cp + g * ICBT + k) * 4) * CB;
#pragma unroll
    for (int t = 0; t < 4; ++t) vstore16(acc_pm[k][t], t, out);
  }
  if (g == 0) vstore16(bacc, chunk * ocbs + ocb, part_gm + bpart_off);
}
