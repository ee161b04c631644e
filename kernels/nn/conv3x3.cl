// SPDX-License-Identifier: MIT
// 3x3 convolution, stride 1, zero padding 1 (the U-Net conv, docs/algorithm.md section 6), CPU
// profile (docs/engine.md section 3): one work-item = OWB output pixels of one row x 16 output
// channels, OWB float16 accumulators, scalar broadcast x float16 weight FMAs, no __local, no
// barriers. Tensors: t[off + n*img + cb*plane + ((y+1)*PITCH(W) + x+1)*16 + l], plane =
// (H+2)*PITCH(W)*16. Forward weights wf[(((ocb*C + c)*3 + ky)*3 + kx)*16 + l]; the same kernel
// computes bwd-data with the flipped, transposed packing. Backward weights: row-split partials +
// fixed-order sum. -DUSE_LOCAL=1 selects the GPU profile of conv3x3_fwd and
// conv3x3_bwd_weights_partial (same arguments, same layouts, same partials): work-group tiles
// staged in __local memory with barriers (docs/engine.md section 4), tile sizes as -D parameters
// below. The OC == 1 kernels have one (register-tiled) body for both profiles. Layers with many
// channels use conv3x3_winograd.cl instead in the CPU profile (same layouts and partials).
#include "nn/tensor.clh"

#ifndef USE_LOCAL
#define USE_LOCAL 0
#endif

#if USE_LOCAL
// GPU profile, forward / bwd-data: a work-group computes a GTW x GTH output tile of one
// 16-channel output block; a work-item WPX consecutive pixels x WOC output channels (lanes
// q*WOC .. q*WOC+WOC-1 of the block). Local size (GTW/WPX, GTH, 16/WOC). Per chunk of KC input
// channels, the (GTH+2) x (GTW+2) x KC input window and the KC x 9 x 16 weights are staged.
#ifndef GTW
#define GTW 32
#endif
#ifndef GTH
#define GTH 4
#endif
#ifndef WPX
#define WPX 4
#endif
#ifndef WOC
#define WOC 4
#endif
#ifndef KC
#define KC 8
#endif
// GPU profile, bwd-weights: a work-group owns KCW input channels x 9 taps x 16 output
// channels of one row chunk; work-item (p, q, k) = pixel lane p of PXG, lanes q*WOC.. of the
// output block, input channel k. Rows are walked in segments of PXG*SPX pixels staged in
// __local (dy: all 16 lanes, x: KCW channels x 3 rows); the PXG per-lane sums are added in
// fixed order at the end. Local size (PXG, 16/WOC, KCW).
#ifndef PXG
#define PXG 8
#endif
#ifndef SPX
#define SPX 4
#endif
#ifndef KCW
#define KCW 4
#endif
#if GTW % WPX != 0 || GTH < 1 || WPX < 1
#error "GTW must be a multiple of WPX"
#endif
#if WOC != 4 && WOC != 8 && WOC != 16
#error "WOC must be 4, 8 or 16"
#endif
#if (KC != 1 && KC != 2 && KC != 4 && KC != 8 && KC != 16) || \
    (KCW != 1 && KCW != 2 && KCW != 4 && KCW != 8 && KCW != 16)
#error "KC and KCW must divide 16"
#endif
#if PXG < 1 || SPX < 1
#error "PXG and SPX must be >= 1"
#endif
#define REALV NN_CAT(REAL, WOC)
#define VLOADV NN_CAT(vload, WOC)
#define VSTOREV NN_CAT(vstore, WOC)
#define LQ (CB / WOC)
#endif  // USE_LOCAL

#ifndef OWB
#define OWB 16
#endif
#if OWB < 1 || OWB > 16
#error "OWB must be in [1, 16]"
#endif
#ifndef ICB
#define ICB 2
#endif
#if ICB != 1 && ICB != 2 && ICB != 4
#error "ICB must be 1, 2 or 4"
#endif

// out(n, ocb, y, x0..x0+OWB) (+)= bias + sum_c sum_ky,kx in(n, c, y+ky-1, x+kx-1) * w.
// CPU profile global: (ceil(W/OWB), H, N*ocbs), local NULL. GPU profile (USE_LOCAL):
// global (ceil(W/GTW)*GTW/WPX, ceil(H/GTH)*GTH, N*ocbs*16/WOC), local (GTW/WPX, GTH, 16/WOC).
__kernel void conv3x3_fwd(
    NN_CONV_FWD_PARAMS(w), const int ocbs, const int accumulate, const int H, const int W) {
#if USE_LOCAL
  __local REAL in_l[KC * (GTH + 2) * (GTW + 2)];
  __local REAL w_l[KC * 9 * CB];
  const int tx = get_local_id(0);
  const int ty = get_local_id(1);
  const int q = get_local_id(2);
  const int lid = (q * GTH + ty) * (GTW / WPX) + tx;
  const int threads = (GTW / WPX) * GTH * LQ;
  const int tile_x = get_group_id(0) * GTW;
  const int tile_y = get_group_id(1) * GTH;
  const int n = get_group_id(2) / ocbs;
  const int ocb = get_group_id(2) % ocbs;
  const int x0 = tile_x + tx * WPX;
  const int y = tile_y + ty;
  const int pitch = PITCH(W);
  const int plane = nn_plane(H, W);

  REAL bias_pm[WOC];
  for (int l = 0; l < WOC; ++l) {
    const int oc = ocb * CB + q * WOC + l;
    bias_pm[l] = oc < bias_count ? bias_gm[bias_off + oc] : (REAL)0;
  }
  const REALV b = VLOADV(0, bias_pm);
  REALV acc_pm[WPX];
#pragma unroll
  for (int i = 0; i < WPX; ++i) acc_pm[i] = b;

  __global const REAL* ib = NN_IMAGE(in, n);
  __global const REAL* wb = w_gm + w_off + ocb * C * 9 * CB;
  // Every work-item of the group runs the same number of chunks (C is uniform), so the
  // barriers are reached by all, also by work-items outside the image.
  for (int c0 = 0; c0 < C; c0 += KC) {
    barrier(CLK_LOCAL_MEM_FENCE);
    // Input window: padded rows tile_y .. tile_y+GTH+1, padded columns tile_x .. tile_x+GTW+1;
    // e runs over (row, col, channel) with the channel fastest, as in global memory.
    for (int e = lid; e < KC * (GTH + 2) * (GTW + 2); e += threads) {
      const int cc = e % KC;
      const int col = (e / KC) % (GTW + 2);
      const int row = e / (KC * (GTW + 2));
      const int c = c0 + cc;
      const int yy = tile_y + row;
      const int xx = tile_x + col;
      REAL v = (REAL)0;
      if (c < C && yy < H + 2 && xx < W + 2)
        v = ib[(c >> 4) * plane + (yy * pitch + xx) * CB + (c & 15)];
      in_l[(cc * (GTH + 2) + row) * (GTW + 2) + col] = v;
    }
    for (int e = lid; e < KC * 9 * CB; e += threads)
      w_l[e] = c0 + e / (9 * CB) < C ? wb[c0 * 9 * CB + e] : (REAL)0;
    barrier(CLK_LOCAL_MEM_FENCE);
    for (int cc = 0; cc < KC; ++cc) {
      __local const REAL* rp = in_l + (cc * (GTH + 2) + ty) * (GTW + 2) + tx * WPX;
#pragma unroll
      for (int ky = 0; ky < 3; ++ky) {
        REAL r_pm[WPX + 2];
#pragma unroll
        for (int j = 0; j < WPX + 2; ++j) r_pm[j] = rp[ky * (GTW + 2) + j];
#pragma unroll
        for (int kx = 0; kx < 3; ++kx) {
          const REALV wv = VLOADV(0, w_l + (cc * 9 + ky * 3 + kx) * CB + q * WOC);
#pragma unroll
          for (int i = 0; i < WPX; ++i) acc_pm[i] = fma((REALV)(r_pm[i + kx]), wv, acc_pm[i]);
        }
      }
    }
  }
  if (y >= H) return;
  __global REAL* op = NN_IMAGE(out, n) + ocb * plane + nn_pixel(pitch, y, x0) + q * WOC;
#pragma unroll
  for (int i = 0; i < WPX; ++i) {
    if (x0 + i < W) {
      REALV v = acc_pm[i];
      if (accumulate) v += VLOADV(0, op + i * CB);
      VSTOREV(v, 0, op + i * CB);
    }
  }
#else
  const NnRowItem it = nn_row_item(OWB, ocbs);
  const int x0 = it.x0;
  const int y = it.y;
  const int n = it.n;
  const int ocb = it.block;
  if (x0 >= W || y >= H) return;
  const int pitch = PITCH(W);
  const int plane = nn_plane(H, W);

  REAL16 acc_pm[OWB];
  const REAL16 b = nn_block_bias(bias_gm + bias_off, bias_count, ocb);
#pragma unroll
  for (int i = 0; i < OWB; ++i) acc_pm[i] = b;

  __global const REAL* wp = w_gm + w_off + ocb * C * 9 * CB;
  __global const REAL* ip = NN_IMAGE(in, n) + (y * pitch + x0) * CB;
  for (int c = 0; c < C; ++c) {
    __global const REAL* p = ip + (c >> 4) * plane + (c & 15);
    __global const REAL* wc = wp + c * 9 * CB;
#pragma unroll
    for (int ky = 0; ky < 3; ++ky) {
      REAL r_pm[OWB + 2];
#pragma unroll
      for (int j = 0; j < OWB + 2; ++j) r_pm[j] = p[(ky * pitch + j) * CB];
#pragma unroll
      for (int kx = 0; kx < 3; ++kx) {
        const REAL16 wv = vload16(ky * 3 + kx, wc);
#pragma unroll
        for (int i = 0; i < OWB; ++i) acc_pm[i] = fma((REAL16)(r_pm[i + kx]), wv, acc_pm[i]);
      }
    }
  }

  __global REAL* op = NN_IMAGE(out, n) + ocb * plane + nn_pixel(pitch, y, x0);
  NN_STORE_PIXELS(acc_pm, OWB, W - x0, accumulate, op);
#endif  // USE_LOCAL
}

#ifndef OWB1
#define OWB1 8
#endif

inline REAL nn_hsum16(REAL16 v) {
  const NN_CAT(REAL, 8) a = v.lo + v.hi;
  const REAL4 b = a.lo + a.hi;
  const NN_CAT(REAL, 2) c = b.lo + b.hi;
  return c.lo + c.hi;
}

// OC == 1 (the U-Net's last conv): lanes = input channels, so one float16 FMA covers 16 input
// channels of one tap and each output is a fixed-order horizontal sum. Weights packed
// [cb][ky][kx][16] = w[0][16*cb + l][ky][kx]. A work-item: OWB1 pixels of a row.
// global: (ceil(W/OWB1), H, N).
__kernel void conv3x3_fwd_oc1(NN_TENSOR_IN(in),
                              const int C,
                              NN_ARRAY_IN(w),
                              NN_ARRAY_IN(bias),
                              NN_TENSOR_OUT(out),
                              const int accumulate,
                              const int H,
                              const int W) {
  const int x0 = get_global_id(0) * OWB1;
  const int y = get_global_id(1);
  const int n = get_global_id(2);
  if (x0 >= W || y >= H) return;
  const int pitch = PITCH(W);
  const int plane = nn_plane(H, W);
  REAL16 acc_pm[OWB1];
#pragma unroll
  for (int i = 0; i < OWB1; ++i) acc_pm[i] = (REAL16)(0);
  const int cbs = nn_blocks(C);
  for (int cb = 0; cb < cbs; ++cb) {
    __global const REAL* p = NN_IMAGE(in, n) + cb * plane + (y * pitch + x0) * CB;
    __global const REAL* wc = w_gm + w_off + cb * 9 * CB;
#pragma unroll
    for (int ky = 0; ky < 3; ++ky) {
      REAL16 r_pm[OWB1 + 2];
#pragma unroll
      for (int j = 0; j < OWB1 + 2; ++j) r_pm[j] = vload16(ky * pitch + j, p);
#pragma unroll
      for (int kx = 0; kx < 3; ++kx) {
        const REAL16 wv = vload16(ky * 3 + kx, wc);
#pragma unroll
        for (int i = 0; i < OWB1; ++i) acc_pm[i] = fma(r_pm[i + kx], wv, acc_pm[i]);
      }
    }
  }
  const REAL b = bias_gm[bias_off];
  __global REAL* op = NN_IMAGE(out, n) + nn_pixel(pitch, y, x0);
#pragma unroll
  for (int i = 0; i < OWB1; ++i) {
    if (x0 + i < W) {
      REAL16 v = (REAL16)(0);
      v.s0 = b + nn_hsum16(acc_pm[i]);
      if (accumulate) v += vload16(i, op);
      vstore16(v, i, op);
    }
  }
}

// Partial weight gradients of one row chunk: a work-item owns ICB input channels x 9 taps x
// 16 output channels. part[((chunk*ocbs + ocb)*Cp + c)*9 + t][16], Cp = ceil(C/ICB)*ICB; the
// bias partial (from the work-items of channel group 0) at bpart[(chunk*ocbs + ocb)*16 + l].
// Rows r = n*H + y in [chunk*rows_per_chunk, ...). CPU profile global: (ceil(C/ICB)*ocbs,
// chunks). GPU profile (USE_LOCAL): ICB := KCW; global (PXG*ceil(C/KCW), ocbs*16/WOC,
// KCW*chunks), local (PXG, 16/WOC, KCW).
__kernel void conv3x3_bwd_weights_partial(NN_WEIGHT_PARTIAL_PARAMS) {
#if USE_LOCAL
  __local REAL dy_l[PXG * SPX * CB];
  __local REAL x_l[KCW * 3 * (PXG * SPX + 2)];
  __local REALV red_l[KCW * LQ * PXG];
  const int p = get_local_id(0);
  const int q = get_local_id(1);
  const int k = get_local_id(2);
  const int lid = (k * LQ + q) * PXG + p;
  const int threads = PXG * LQ * KCW;
  const int g = get_group_id(0);
  const int ocb = get_group_id(1);
  const int chunk = get_group_id(2);
  const int groups = (C + KCW - 1) / KCW;
  const int seg = PXG * SPX;
  const int pitch = PITCH(W);
  const int plane = nn_plane(H, W);
  const int2 rows = nn_chunk_rows(chunk, rows_per_chunk, N * H);

  REALV acc_pm[9];
#pragma unroll
  for (int t = 0; t < 9; ++t) acc_pm[t] = (REALV)(0);
  REALV bacc = (REALV)(0);
  // Trip counts depend on group-uniform values only: every barrier is reached by all.
  for (int r = rows.x; r < rows.y; ++r) {
    const int n = r / H;
    const int y = r % H;
    __global const REAL* dp = NN_IMAGE(dy, n) + ocb * plane + nn_pixel(pitch, y, 0);
    __global const REAL* xp = NN_IMAGE(x, n) + (y * pitch) * CB;
    for (int s0 = 0; s0 < W; s0 += seg) {
      barrier(CLK_LOCAL_MEM_FENCE);
      // dy pixels s0 .. s0+seg-1 of row y (0 beyond W): contiguous in global memory.
      for (int e = lid; e < seg * CB; e += threads)
        dy_l[e] = s0 + e / CB < W ? dp[s0 * CB + e] : (REAL)0;
      // x padded rows y .. y+2, padded columns s0 .. s0+seg+1, channels g*KCW .. (fastest).
      for (int e = lid; e < KCW * 3 * (seg + 2); e += threads) {
        const int kk = e % KCW;
        const int col = (e / KCW) % (seg + 2);
        const int ky = e / (KCW * (seg + 2));
        const int c = g * KCW + kk;
        REAL v = (REAL)0;
        if (c < C && s0 + col < W + 2)
          v = xp[(c >> 4) * plane + (ky * pitch + s0 + col) * CB + (c & 15)];
        x_l[(kk * 3 + ky) * (seg + 2) + col] = v;
      }
      barrier(CLK_LOCAL_MEM_FENCE);
      for (int jj = 0; jj < SPX; ++jj) {
        const int j = jj * PXG + p;
        const REALV d = VLOADV(0, dy_l + j * CB + q * WOC);
        bacc += d;
        __local const REAL* xw = x_l + k * 3 * (seg + 2) + j;
#pragma unroll
        for (int ky = 0; ky < 3; ++ky)
#pragma unroll
          for (int kx = 0; kx < 3; ++kx)
            acc_pm[ky * 3 + kx] = fma((REALV)(xw[ky * (seg + 2) + kx]), d, acc_pm[ky * 3 + kx]);
      }
    }
  }

  // Sum the PXG pixel lanes in fixed order (taps 0..8, then the bias sum as "tap" 9).
  const int c = g * KCW + k;
  __global REAL* out =
      part_gm + part_off + (((chunk * ocbs + ocb) * groups * KCW + c) * 9) * CB + q * WOC;
  __local REALV* mine = red_l + (k * LQ + q) * PXG;
#pragma unroll
  for (int t = 0; t < 10; ++t) {
    barrier(CLK_LOCAL_MEM_FENCE);
    mine[p] = t < 9 ? acc_pm[t < 9 ? t : 0] : bacc;
    barrier(CLK_LOCAL_MEM_FENCE);
    if (p == 0) {
      REALV s = mine[0];
      for (int i = 1; i < PXG; ++i) s += mine[i];
      if (t < 9) {
        VSTOREV(s, 0, out + t * CB);
      } else if (g == 0 && k == 0) {
        VSTOREV(s, 0, part_gm + bpart_off + (chunk * ocbs + ocb) * CB + q * WOC);
      }
    }
  }
#else
  const NnPartialItem w = nn_partial_item(C, ICB, rows_per_chunk, N * H);
  const int g = w.g;
  const int ocb = w.ocb;
  const int pitch = PITCH(W);
  const int plane = nn_plane(H, W);

  REAL16 acc_pm[ICB][9];
  NN_ZERO_2D(acc_pm, ICB, 9);
  REAL16 bacc = (REAL16)(0);

  for (int r = w.rows.x; r < w.rows.y; ++r) {
    const int n = r / H;
    const int y = r % H;
    __global const REAL* dp = NN_IMAGE(dy, n) + ocb * plane + nn_pixel(pitch, y, 0);
    // Window top-left (padded row y, padded column x) for output pixel (y, x).
    __global const REAL* xp = NN_IMAGE(x, n) + (y * pitch) * CB;
    for (int x = 0; x < W; ++x) {
      const REAL16 d = vload16(x, dp);
      bacc += d;
      // Scalars are broadcast straight from memory (a load-port operation): keeping a sliding
      // window in registers instead costs a register-to-vector shuffle per FMA.
#pragma unroll
      for (int i = 0; i < ICB; ++i) {
        const int c = g * ICB + i;
        __global const REAL* p = xp + (c >> 4) * plane + (c & 15) + x * CB;
#pragma unroll
        for (int ky = 0; ky < 3; ++ky)
#pragma unroll
          for (int kx = 0; kx < 3; ++kx)
            acc_pm[i][ky * 3 + kx] =
                fma((REAL16)(p[(ky * pitch + kx) * CB]), d, acc_pm[i][ky * 3 + kx]);
      }
    }
  }

  NN_STORE_WEIGHT_PARTIALS(acc_pm, bacc, ICB, 9, g, w.groups * ICB, w.chunk, ocbs, ocb);
#endif  // USE_LOCAL
}

// OC == 1 weight gradient, lanes over input channels: a work-item owns one input-channel
// block x 9 taps over a chunk of rows: part[((chunk*cbs + cb)*9 + t)*16 + l] =
// sum x[16*cb + l][y+ky-1][x+kx-1] * dy[0][y][x]; bias partial bpart[chunk] (from cb == 0).
// global: (cbs, chunks).
__kernel void conv3x3_bwd_weights_oc1_partial(NN_TENSOR_IN(x),
                                              const int C,
                                              NN_TENSOR_IN(dy),
                                              const int N,
                                              const int H,
                                              const int W,
                                              const int rows_per_chunk,
                                              NN_ARRAY_OUT(part),
                                              const int bpart_off) {
  // One output block: channel group g = block cb of the input, groups = cbs.
  const NnPartialItem w = nn_partial_item(C, CB, rows_per_chunk, N * H);
  const int cb = w.g;
  const int pitch = PITCH(W);
  const int plane = nn_plane(H, W);
  REAL16 acc_pm[9];
#pragma unroll
  for (int t = 0; t < 9; ++t) acc_pm[t] = (REAL16)(0);
  REAL bacc = (REAL)0;
  for (int r = w.rows.x; r < w.rows.y; ++r) {
    const int n = r / H;
    const int y = r % H;
    __global const REAL* dp = NN_IMAGE(dy, n) + nn_pixel(pitch, y, 0);
    __global const REAL* xp = NN_IMAGE(x, n) + cb * plane + (y * pitch) * CB;
    for (int x = 0; x < W; ++x) {
      const REAL d = dp[x * CB];
      bacc += d;
      const REAL16 dv = (REAL16)(d);
#pragma unroll
      for (int ky = 0; ky < 3; ++ky)
#pragma unroll
        for (int kx = 0; kx < 3; ++kx)
          acc_pm[ky * 3 + kx] = fma(vload16(ky * pitch + x + kx, xp), dv, acc_pm[ky * 3 + kx]);
    }
  }
  __global REAL* out = part_gm + part_off + ((w.chunk * w.groups + cb) * 9) * CB;
#pragma unroll
  for (int t = 0; t < 9; ++t) vstore16(acc_pm[t], t, out);
  if (cb == 0) part_gm[bpart_off + w.chunk] = bacc;
}

// dw[c*9 + t] = sum over chunks (in order) of the OC == 1 partials; db[0] = sum of the bias
// partials. global: C*9 + 1.
__kernel void conv3x3_reduce_oc1(NN_ARRAY_IN(part),
                                 const int bpart_off,
                                 const int chunks,
                                 const int C,
                                 NN_ARRAY_OUT(dw),
                                 NN_ARRAY_OUT(db)) {
  const int e = get_global_id(0);
  const int cbs = nn_blocks(C);
  if (e < C * 9) {
    const int c = e / 9;
    const int t = e % 9;
    __global const REAL* p = part_gm + part_off + (c / CB * 9 + t) * CB + c % CB;
    dw_gm[dw_off + e] = nn_add_strided((REAL)0, p, cbs * 9 * CB, chunks);
  } else if (e == C * 9) {
    db_gm[db_off] = nn_add_strided((REAL)0, part_gm + bpart_off, 1, chunks);
  }
}
