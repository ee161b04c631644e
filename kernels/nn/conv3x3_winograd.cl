// SPDX-License-Identifier: MIT
// 3x3 convolution (stride 1, zero padding 1) by Winograd F(2x2, 3x3), CPU profile: the same
// operation, tensors and packed weights as conv3x3_fwd (conv3x3.cl), with 16 multiplies per
// 2x2 output tile and channel pair instead of 36 (Lavin & Gray 2016). Y = A^T [U . V] A with
// U = G g G^T (weights) and V = B^T d B (4x4 input tile d at padded (2ty, 2tx)):
//   B^T = [1 0 -1 0; 0 1 1 0; 0 -1 1 0; 0 1 0 -1], G = [1 0 0; .5 .5 .5; .5 -.5 .5; 0 0 1],
//   A^T = [1 1 1 0; 0 1 -1 -1].
// A work-item owns WR tiles of one tile row (2 output rows x 2*WR columns) x WOB blocks of 16
// output channels: per 16-channel input block it transforms its input tiles with float16
// arithmetic over the channel lanes into private memory, then accumulates the 16 positions as
// broadcast-scalar x float16 weight FMAs. No __local, no barriers; a fixed summation order.
// The weight gradient by F(3x3, 2x2) is the last kernel of this file. The host
// (host/launch/nn/conv3x3.cpp) always passes WR, WOB and WRW from NnTiles.
#include "nn/tensor.clh"

#ifndef WR
#define WR 8
#endif
#if WR < 1 || WR > 16
#error "WR must be in [1, 16]"
#endif
// Output blocks per work-item of conv3x3_wino_fwd (1 or 2): 2 shares each broadcast input
// value between two weight vectors (fewer loads per FMA).
#ifndef WOB
#define WOB 1
#endif
#if WOB != 1 && WOB != 2
#error "WOB must be 1 or 2"
#endif

// V = B^T d B of one 4x4 input tile over the 16 channel lanes of a block: d[i][j] at
// ip[row_off[i] + col_off[j]]; lanes where `keep` is 0 become 0. Writes the 16 positions
// p = 4i + j as float16 at v[p*16].
inline void wino_input_tile(
    __global const REAL* ip, const int* row_off, const int* col_off, const RINT16 keep, REAL* v) {
  REAL16 e_pm[4][4];  // B^T d (rows transformed)
#pragma unroll
  for (int j = 0; j < 4; ++j) {
    const REAL16 d0 = vload16(0, ip + row_off[0] + col_off[j]);
    const REAL16 d1 = vload16(0, ip + row_off[1] + col_off[j]);
    const REAL16 d2 = vload16(0, ip + row_off[2] + col_off[j]);
    const REAL16 d3 = vload16(0, ip + row_off[3] + col_off[j]);
    e_pm[0][j] = d0 - d2;
    e_pm[1][j] = d1 + d2;
    e_pm[2][j] = d2 - d1;
    e_pm[3][j] = d1 - d3;
  }
  const REAL16 zero = (REAL16)(0);
#pragma unroll
  for (int i = 0; i < 4; ++i) {
    vstore16(select(zero, e_pm[i][0] - e_pm[i][2], keep), i * 4 + 0, v);
    vstore16(select(zero, e_pm[i][1] + e_pm[i][2], keep), i * 4 + 1, v);
    vstore16(select(zero, e_pm[i][2] - e_pm[i][1], keep), i * 4 + 2, v);
    vstore16(select(zero, e_pm[i][1] - e_pm[i][3], keep), i * 4 + 3, v);
  }
}

// Transformed weights: u[((blk*C + c)*16 + p)*16 + l] = (G g G^T)[p / 4][p % 4] for the 3x3
// kernel g[ky][kx] = packed[((blk*C + c)*9 + ky*3 + kx)*16 + l], for c < C; zero for
// C <= c < Cp (Cp = 16 * ceil(C/16)). `packed` is either conv3x3 packing (forward or the
// flipped bwd-data one: both are [blocks][C][9][16]). global: blocks * Cp * 16.
__kernel void conv3x3_wino_pack(
    NN_ARRAY_IN(packed), const int C, const int Cp, const int count, NN_ARRAY_OUT(u)) {
  const int e = get_global_id(0);
  if (e >= count) return;
  const int l = e % CB;
  const int c = (e / CB) % Cp;
  const int blk = e / (CB * Cp);
  __global REAL* u = u_gm + u_off + ((blk * Cp + c) * 16) * CB + l;
  if (c >= C) {
    for (int p = 0; p < 16; ++p) u[p * CB] = (REAL)0;
    return;
  }
  __global const REAL* g = packed_gm + packed_off + ((blk * C + c) * 9) * CB + l;
  REAL t[4][3];  // G g
  for (int kx = 0; kx < 3; ++kx) {
    const REAL g0 = g[kx * CB], g1 = g[(3 + kx) * CB], g2 = g[(6 + kx) * CB];
    t[0][kx] = g0;
    t[1][kx] = (REAL)0.5 * (g0 + g1 + g2);
    t[2][kx] = (REAL)0.5 * (g0 - g1 + g2);
    t[3][kx] = g2;
  }
  for (int i = 0; i < 4; ++i) {  // (G g) G^T
    const REAL a = t[i][0], b = t[i][1], d = t[i][2];
    u[(i * 4 + 0) * CB] = a;
    u[(i * 4 + 1) * CB] = (REAL)0.5 * (a + b + d);
    u[(i * 4 + 2) * CB] = (REAL)0.5 * (a - b + d);
    u[(i * 4 + 3) * CB] = d;
  }
}

// out(n, ocb, y, x) (+)= bias + conv for the output blocks ocb = ocb_first + g*WOB + o
// (g < groups, o < WOB). Same arguments as conv3x3_fwd otherwise, with `u` from
// conv3x3_wino_pack. global: (ceil(ceil(W/2) / WR), ceil(H/2), N*groups), local (1, 1, 1).
__kernel void conv3x3_wino_fwd(NN_CONV_FWD_PARAMS(u),
                               const int ocb_first,
                               const int groups,
                               const int accumulate,
                               const int H,
                               const int W) {
  const int tx0 = get_global_id(0) * WR;
  const int ty = get_global_id(1);
  const int n = get_global_id(2) / groups;
  const int ocb = ocb_first + (get_global_id(2) % groups) * WOB;
  const int tiles_x = (W + 1) / 2;
  if (tx0 >= tiles_x || 2 * ty >= H) return;
  const int pitch = PITCH(W);
  const int plane = nn_plane(H, W);
  const int cbs = nn_blocks(C);
  const int cp = cbs * CB;

  // Padded input rows 2ty .. 2ty+3 and columns 2tx .. 2tx+3; a row or column past the bottom /
  // right halo (odd H / W) reads the halo instead, which is zero, so no garbage enters a tile.
  int row_off[4];
#pragma unroll
  for (int i = 0; i < 4; ++i) row_off[i] = min(2 * ty + i, H + 1) * pitch * CB;
  int col_off[2 * WR + 2];
#pragma unroll
  for (int j = 0; j < 2 * WR + 2; ++j) col_off[j] = min(2 * tx0 + j, W + 1) * CB;

  REAL16 acc_pm[16 * WOB * WR];  // [p][o][r]
  for (int e = 0; e < 16 * WOB * WR; ++e) acc_pm[e] = (REAL16)(0);
  REAL v_pm[WR * 16 * CB];  // [r][p][input lane]

  __global const REAL* ib = NN_IMAGE(in, n);
  __global const REAL* ub = u_gm + u_off + (ocb * cp) * 16 * CB;
  for (int cb = 0; cb < cbs; ++cb) {
    __global const REAL* ip = ib + cb * plane;
    const RINT16 keep = (RINT16)(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15) <
                        (RINT16)((RINT)(C - cb * CB));
    // V = B^T d B per tile, over the 16 input channels of this block (lanes >= C zeroed).
    for (int r = 0; r < WR; ++r)
      wino_input_tile(ip, row_off, col_off + 2 * r, keep, v_pm + r * 16 * CB);
    // M[p] += V[p] U[p]: per position, 16 channels x WOB blocks x WR tiles of float16 FMAs.
    __global const REAL* uc = ub + (cb * CB) * 16 * CB;
    for (int p = 0; p < 16; ++p) {
      REAL16 a_pm[WOB * WR];
#pragma unroll
      for (int e = 0; e < WOB * WR; ++e) a_pm[e] = acc_pm[p * WOB * WR + e];
#pragma unroll
      for (int cc = 0; cc < CB; ++cc) {
        const REAL16 u0 = vload16(cc * 16 + p, uc);
#if WOB == 2
        const REAL16 u1 = vload16(cc * 16 + p, uc + cp * 16 * CB);
#endif
#pragma unroll
        for (int r = 0; r < WR; ++r) {
          const REAL16 v = (REAL16)(v_pm[(r * 16 + p) * CB + cc]);
          a_pm[r] = fma(v, u0, a_pm[r]);
#if WOB == 2
          a_pm[WR + r] = fma(v, u1, a_pm[WR + r]);
#endif
        }
      }
#pragma unroll
      for (int e = 0; e < WOB * WR; ++e) acc_pm[p * WOB * WR + e] = a_pm[e];
    }
  }

  for (int o = 0; o < WOB; ++o) {
    const REAL16 b = nn_block_bias(bias_gm + bias_off, bias_count, ocb + o);
    __global REAL* ob = NN_IMAGE(out, n) + (ocb + o) * plane;
    for (int r = 0; r < WR; ++r) {
      const int x = 2 * (tx0 + r);
      if (x >= W) break;
      // Y = A^T M A: columns first (s[i][j], i = output row), then rows.
      REAL16 s_pm[2][4];
#pragma unroll
      for (int j = 0; j < 4; ++j) {
        const int e = o * WR + r;
        const REAL16 m0 = acc_pm[(0 + j) * WOB * WR + e], m1 = acc_pm[(4 + j) * WOB * WR + e];
        const REAL16 m2 = acc_pm[(8 + j) * WOB * WR + e], m3 = acc_pm[(12 + j) * WOB * WR + e];
        s_pm[0][j] = m0 + m1 + m2;
        s_pm[1][j] = m1 - m2 - m3;
      }
#pragma unroll
      for (int i = 0; i < 2; ++i) {
        const int y = 2 * ty + i;
        if (y >= H) break;
        __global REAL* op = ob + nn_pixel(pitch, y, x);
        REAL16 y0 = b + (s_pm[i][0] + s_pm[i][1] + s_pm[i][2]);
        if (accumulate) y0 += vload16(0, op);
        vstore16(y0, 0, op);
        if (x + 1 < W) {
          REAL16 y1 = b + (s_pm[i][1] - s_pm[i][2] - s_pm[i][3]);
          if (accumulate) y1 += vload16(1, op);
          vstore16(y1, 1, op);
        }
      }
    }
  }
}

#ifndef WRW
#define WRW 4
#endif
#if WRW < 1 || WRW > 16
#error "WRW must be in [1, 16]"
#endif

// Weight gradient by Winograd F(3x3, 2x2): per 2x2 tile f of dy (at output (2ty, 2tx)) and the
// 4x4 input tile d at padded (2ty, 2tx), the 3x3 correlation dW += corr(d, f) is
// A^T [(G f G^T) . (B^T d B)] A with
//   B^T = [1 0 -1 0; 0 1 1 0; 0 -1 1 0; 0 1 0 -1] (the forward's, so the input transform is
//   shared; the usual F(3, 2) has the last row negated, and G here with it),
//   G = [1 0; .5 .5; .5 -.5; 0 -1], A^T = [1 1 1 0; 0 1 -1 0; 0 1 1 1],
// and the 4x4 products are summed over tiles before the A transform. A work-item owns one
// 16-channel input block x one 16-channel output block over a chunk of tile rows (tile rows
// tr = n*ceil(H/2) + ty in [chunk*rows_per_chunk, ...)), walked in segments of WRW tiles, and
// writes the same partials as conv3x3_bwd_weights_partial with Cp = 16*ceil(C/16):
// part[((chunk*ocbs + ocb)*Cp + c)*9 + t][16], bias partial bpart[(chunk*ocbs + ocb)*16 + l]
// (from cb == 0). Channels >= C of the last block give partial rows that are never read.
// global: (ceil(C/16) * ocbs, chunks), local (1, 1).
__kernel void conv3x3_wino_bwd_weights_partial(NN_WEIGHT_PARTIAL_PARAMS) {
  const int th = (H + 1) / 2;
  const NnPartialItem w = nn_partial_item(C, CB, rows_per_chunk, N * th);
  const int cb = w.g;
  const int ocb = w.ocb;
  const int pitch = PITCH(W);
  const int plane = nn_plane(H, W);
  const int tiles_x = (W + 1) / 2;

  REAL16 acc_pm[16 * CB];  // [p][input lane], float16 over the output lanes
  for (int e = 0; e < 16 * CB; ++e) acc_pm[e] = (REAL16)(0);
  REAL16 bacc = (REAL16)(0);
  REAL v_pm[WRW * 16 * CB];  // [t][p][input lane]
  REAL16 f_pm[WRW * 16];     // [t][p]
  const RINT16 all_lanes = (RINT16)(-1);

  for (int tr = w.rows.x; tr < w.rows.y; ++tr) {
    const int n = tr / th;
    const int ty = tr % th;
    __global const REAL* xb = NN_IMAGE(x, n) + cb * plane;
    __global const REAL* db = NN_IMAGE(dy, n) + ocb * plane;
    int row_off[4];
#pragma unroll
    for (int i = 0; i < 4; ++i) row_off[i] = min(2 * ty + i, H + 1) * pitch * CB;
    const int dy_row0 = (2 * ty + 1) * pitch * CB;
    const int dy_row1 = (2 * ty + 2) * pitch * CB;
    const int y1_ok = 2 * ty + 1 < H;
    for (int tx0 = 0; tx0 < tiles_x; tx0 += WRW) {
      for (int t = 0; t < WRW; ++t) {
        const int x = 2 * (tx0 + t);
        // dy tile (0 outside the image), G f G^T over the output lanes.
        REAL16 f00 = (REAL16)(0), f01 = (REAL16)(0), f10 = (REAL16)(0), f11 = (REAL16)(0);
        if (x < W) {
          const int c0 = (x + 1) * CB;
          f00 = vload16(0, db + dy_row0 + c0);
          if (x + 1 < W) f01 = vload16(1, db + dy_row0 + c0);
          if (y1_ok) {
            f10 = vload16(0, db + dy_row1 + c0);
            if (x + 1 < W) f11 = vload16(1, db + dy_row1 + c0);
          }
        }
        bacc += (f00 + f01) + (f10 + f11);
        // Rows: G f (4 x 2), then columns: (G f) G^T (4 x 4).
        REAL16 gf[4][2];
        gf[0][0] = f00;
        gf[0][1] = f01;
        gf[1][0] = (REAL)0.5 * (f00 + f10);
        gf[1][1] = (REAL)0.5 * (f01 + f11);
        gf[2][0] = (REAL)0.5 * (f00 - f10);
        gf[2][1] = (REAL)0.5 * (f01 - f11);
        gf[3][0] = -f10;
        gf[3][1] = -f11;
#pragma unroll
        for (int i = 0; i < 4; ++i) {
          f_pm[t * 16 + i * 4 + 0] = gf[i][0];
          f_pm[t * 16 + i * 4 + 1] = (REAL)0.5 * (gf[i][0] + gf[i][1]);
          f_pm[t * 16 + i * 4 + 2] = (REAL)0.5 * (gf[i][0] - gf[i][1]);
          f_pm[t * 16 + i * 4 + 3] = -gf[i][1];
        }
        // Input tile B^T d B over the input lanes (columns past the right halo read the halo).
        int col_off[4];
#pragma unroll
        for (int j = 0; j < 4; ++j) col_off[j] = min(x + j, W + 1) * CB;
        wino_input_tile(xb, row_off, col_off, all_lanes, v_pm + t * 16 * CB);
      }
      // M[p][c] += V[p][c] F[p] over the segment's tiles.
      for (int p = 0; p < 16; ++p) {
        REAL16 a_pm[CB];
#pragma unroll
        for (int c = 0; c < CB; ++c) a_pm[c] = acc_pm[p * CB + c];
        for (int t = 0; t < WRW; ++t) {
          const REAL16 f = f_pm[t * 16 + p];
          __private const REAL* vp = v_pm + (t * 16 + p) * CB;
#pragma unroll
          for (int c = 0; c < CB; ++c) a_pm[c] = fma((REAL16)(vp[c]), f, a_pm[c]);
        }
#pragma unroll
        for (int c = 0; c < CB; ++c) acc_pm[p * CB + c] = a_pm[c];
      }
    }
  }

  // dW = A^T M A per input channel: columns first (s[i][j], i = ky), then rows (kx).
  const int cp = w.groups * CB;
  __global REAL* out = part_gm + part_off + ((w.chunk * ocbs + ocb) * cp + cb * CB) * 9 * CB;
  for (int c = 0; c < CB; ++c) {
    REAL16 s_pm[3][4];
#pragma unroll
    for (int j = 0; j < 4; ++j) {
      const REAL16 m0 = acc_pm[(0 + j) * CB + c], m1 = acc_pm[(4 + j) * CB + c];
      const REAL16 m2 = acc_pm[(8 + j) * CB + c], m3 = acc_pm[(12 + j) * CB + c];
      s_pm[0][j] = m0 + m1 + m2;
      s_pm[1][j] = m1 - m2;
      s_pm[2][j] = m1 + m2 + m3;
    }
#pragma unroll
    for (int i = 0; i < 3; ++i) {
      vstore16(s_pm[i][0] + s_pm[i][1] + s_pm[i][2], c * 9 + i * 3 + 0, out);
      vstore16(s_pm[i][1] - s_pm[i][2], c * 9 + i * 3 + 1, out);
      vstore16(s_pm[i][1] + s_pm[i][2] + s_pm[i][3], c * 9 + i * 3 + 2, out);
    }
  }
  if (cb == 0) vstore16(bacc, w.chunk * ocbs + ocb, part_gm + bpart_off);
}
