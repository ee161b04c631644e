// SPDX-License-Identifier: MIT
// 3x3 convolution (stride 1, zero padding 1) by Winograd F(4x4, 3x3), CPU profile: the same
// operation, tensors, packed weights and work split as conv3x3_wino_fwd (conv3x3_winograd.cl,
// F(2x2, 3x3)), with 4x4 output tiles: 36 multiplies per tile and channel pair instead of
// 4 x 16 = 64 for the four 2x2 tiles that cover it (docs/engine.md section 3). Y = A^T [U . V] A
// with U = G g G^T (weights) and V = B^T d B (6x6 input tile d at padded (4ty, 4tx)).
//
// The matrices (Lavin & Gray 2016; Toom-Cook at the points a = 0, 1, -1, 2, -2 and infinity) are
// those of the 1-D correlation y[i] = sum_k d[i+k] g[k], i < 4, k < 3: with
// M_a(x) = prod_{b != a} (x - b) over the finite points b and N_a = M_a(a),
//   row a of G = (1, a, a^2) / N_a (N = 4, -6, -6, 24, 24), the infinity row (0, 0, 1);
//   row a of B^T = the coefficients of M_a (x^0 .. x^4, then 0), the infinity row those of
//     prod_b (x - b) = x^5 - 5x^3 + 4x (x^0 .. x^5);
//   column a of A^T = (1, a, a^2, a^3), the infinity column (0, 0, 0, 1):
//   B^T = [4  0 -5  0  1  0;        G = [ 1/4     0     0;       A^T = [1  1  1  1  1  0;
//          0 -4 -4  1  1  0;              -1/6  -1/6  -1/6;              0  1 -1  2 -2  0;
//          0  4 -4 -1  1  0;              -1/6   1/6  -1/6;              0  1  1  4  4  0;
//          0 -2 -1  2  1  0;               1/24  1/12  1/6;              0  1 -1  8 -8  1].
//          0  2 -1 -2  1  0;               1/24 -1/12  1/6;
//          0  4  0 -5  0  1],              0     0     1],
// The transforms below are these products in a fixed order (common sub-expressions shared).
// The larger coefficients round more than F(2x2)'s (docs/engine.md section 7 gives the bound).
// A work-item owns WR tiles of one tile row (4 output rows x 4*WR columns) x WOB blocks of 16
// output channels, exactly as conv3x3_wino_fwd does with its 2x2 tiles: per 16-channel input
// block it transforms its input tiles with float16 arithmetic over the channel lanes into
// private memory, then accumulates the 36 positions as broadcast-scalar x float16 weight FMAs.
// No __local, no barriers; a fixed summation order. The host (host/launch/nn/conv3x3.cpp)
// passes WR and WOB from NnTiles (wino_tiles, wino_pairs) when wino_m is 4.
#include "nn/tensor.clh"

#ifndef WR
#define WR 4
#endif
#if WR < 1 || WR > 16
#error "WR must be in [1, 16]"
#endif
#ifndef WOB
#define WOB 1
#endif
#if WOB != 1 && WOB != 2
#error "WOB must be 1 or 2"
#endif

// r0 .. r5 = B^T (d0 .. d5): one column (or row) of the input transform.
#define WINO4_BT(d0, d1, d2, d3, d4, d5, r0, r1, r2, r3, r4, r5) \
  {                                                              \
    const REAL16 s42_ = (d4) - (d2);                             \
    const REAL16 s31_ = (d3) - (d1);                             \
    r0 = (REAL)4 * ((d0) - (d2)) + s42_;                         \
    r1 = ((d3) + (d4)) - (REAL)4 * ((d1) + (d2));                \
    r2 = ((d4) - (d3)) + (REAL)4 * ((d1) - (d2));                \
    r3 = s42_ + (REAL)2 * s31_;                                  \
    r4 = s42_ - (REAL)2 * s31_;                                  \
    r5 = (REAL)4 * ((d1) - (d3)) + ((d5) - (d3));                \
  }

// y0 .. y3 = A^T (m0 .. m5): one column (or row) of the output transform.
#define WINO4_AT(m0, m1, m2, m3, m4, m5, y0, y1, y2, y3) \
  {                                                      \
    const REAL16 p12_ = (m1) + (m2), n12_ = (m1) - (m2); \
    const REAL16 p34_ = (m3) + (m4), n34_ = (m3) - (m4); \
    y0 = ((m0) + p12_) + p34_;                           \
    y1 = n12_ + (REAL)2 * n34_;                          \
    y2 = p12_ + (REAL)4 * p34_;                          \
    y3 = (n12_ + (REAL)8 * n34_) + (m5);                 \
  }

// V = B^T d B of one 6x6 input tile over the 16 channel lanes of a block: d[i][j] at
// ip[row_off[i] + col_off[j]]; lanes where `keep` is 0 become 0. Writes the 36 positions
// p = 6i + j as float16 at v[p*16].
inline void wino4_input_tile(
    __global const REAL* ip, const int* row_off, const int* col_off, const RINT16 keep, REAL* v) {
  REAL16 e_pm[6][6];  // B^T d (rows transformed)
#pragma unroll
  for (int j = 0; j < 6; ++j) {
    const int c = col_off[j];
    const REAL16 d0 = vload16(0, ip + row_off[0] + c), d1 = vload16(0, ip + row_off[1] + c);
    const REAL16 d2 = vload16(0, ip + row_off[2] + c), d3 = vload16(0, ip + row_off[3] + c);
    const REAL16 d4 = vload16(0, ip + row_off[4] + c), d5 = vload16(0, ip + row_off[5] + c);
    WINO4_BT(d0,
             d1,
             d2,
             d3,
             d4,
             d5,
             e_pm[0][j],
             e_pm[1][j],
             e_pm[2][j],
             e_pm[3][j],
             e_pm[4][j],
             e_pm[5][j]);
  }
  const REAL16 zero = (REAL16)(0);
#pragma unroll
  for (int i = 0; i < 6; ++i) {
    REAL16 r0, r1, r2, r3, r4, r5;
    WINO4_BT(e_pm[i][0],
             e_pm[i][1],
             e_pm[i][2],
             e_pm[i][3],
             e_pm[i][4],
             e_pm[i][5],
             r0,
             r1,
             r2,
             r3,
             r4,
             r5);
    vstore16(select(zero, r0, keep), i * 6 + 0, v);
    vstore16(select(zero, r1, keep), i * 6 + 1, v);
    vstore16(select(zero, r2, keep), i * 6 + 2, v);
    vstore16(select(zero, r3, keep), i * 6 + 3, v);
    vstore16(select(zero, r4, keep), i * 6 + 4, v);
    vstore16(select(zero, r5, keep), i * 6 + 5, v);
  }
}

// t0 .. t5 = G (g0, g1, g2): one column (or row) of the weight transform, over 16 lanes.
#define WINO4_G(g0, g1, g2, t0, t1, t2, t3, t4, t5) \
  {                                                 \
    const REAL16 s02_ = (g0) + (g2);                \
    const REAL16 q02_ = (g0) + (REAL)4 * (g2);      \
    t0 = (g0) / (REAL)4;                            \
    t1 = -(s02_ + (g1)) / (REAL)6;                  \
    t2 = -(s02_ - (g1)) / (REAL)6;                  \
    t3 = (q02_ + (REAL)2 * (g1)) / (REAL)24;        \
    t4 = (q02_ - (REAL)2 * (g1)) / (REAL)24;        \
    t5 = (g2);                                      \
  }

// Transformed weights: u[((blk*Cp + c)*36 + p)*16 + l] = (G g G^T)[p / 6][p % 6] for the 3x3
// kernel g[ky][kx] = packed[((blk*C + c)*9 + ky*3 + kx)*16 + l], for c < C; zero for
// C <= c < Cp (Cp = 16 * ceil(C/16)). `packed` is either conv3x3 packing (forward or the
// flipped bwd-data one: both are [blocks][C][9][16]). A work-item transforms the 16 lanes of one
// (blk, c); count = blocks * Cp. global: count.
__kernel void conv3x3_wino4_pack(
    NN_ARRAY_IN(packed), const int C, const int Cp, const int count, NN_ARRAY_OUT(u)) {
  const int e = get_global_id(0);
  if (e >= count) return;
  const int c = e % Cp;
  const int blk = e / Cp;
  __global REAL* u = u_gm + u_off + ((blk * Cp + c) * 36) * CB;
  if (c >= C) {
    for (int p = 0; p < 36; ++p) vstore16((REAL16)(0), p, u);
    return;
  }
  __global const REAL* g = packed_gm + packed_off + ((blk * C + c) * 9) * CB;
  REAL16 t_pm[6][3];  // G g
#pragma unroll
  for (int kx = 0; kx < 3; ++kx) {
    const REAL16 g0 = vload16(kx, g), g1 = vload16(3 + kx, g), g2 = vload16(6 + kx, g);
    WINO4_G(
        g0, g1, g2, t_pm[0][kx], t_pm[1][kx], t_pm[2][kx], t_pm[3][kx], t_pm[4][kx], t_pm[5][kx]);
  }
#pragma unroll
  for (int i = 0; i < 6; ++i) {  // (G g) G^T
    REAL16 r0, r1, r2, r3, r4, r5;
    WINO4_G(t_pm[i][0], t_pm[i][1], t_pm[i][2], r0, r1, r2, r3, r4, r5);
    vstore16(r0, i * 6 + 0, u);
    vstore16(r1, i * 6 + 1, u);
    vstore16(r2, i * 6 + 2, u);
    vstore16(r3, i * 6 + 3, u);
    vstore16(r4, i * 6 + 4, u);
    vstore16(r5, i * 6 + 5, u);
  }
}

// out(n, ocb, y, x) (+)= bias + conv for the output blocks ocb = ocb_first + g*WOB + o
// (g < groups, o < WOB). Same arguments as conv3x3_wino_fwd, with `u` from conv3x3_wino4_pack.
// global: (ceil(ceil(W/4) / WR), ceil(H/4), N*groups), local (1, 1, 1).
__kernel void conv3x3_wino4_fwd(NN_CONV_FWD_PARAMS(u),
                                const int ocb_first,
                                const int groups,
                                const int accumulate,
                                const int H,
                                const int W) {
  const int tx0 = get_global_id(0) * WR;
  const int ty = get_global_id(1);
  const int n = get_global_id(2) / groups;
  const int ocb = ocb_first + (get_global_id(2) % groups) * WOB;
  const int tiles_x = (W + 3) / 4;
  if (tx0 >= tiles_x || 4 * ty >= H) return;
  const int pitch = PITCH(W);
  const int plane = nn_plane(H, W);
  const int cbs = nn_blocks(C);
  const int cp = cbs * CB;

  // Padded input rows 4ty .. 4ty+5 and columns 4tx .. 4tx+5. A row past the bottom halo
  // (H + 1) would be the next block's or image's first row, and a column past the right halo
  // the row's padding: both read the halo instead, which is zero, so that no other value enters
  // a tile (the outputs they would feed are past the image and not stored).
  int row_off[6];
#pragma unroll
  for (int i = 0; i < 6; ++i) row_off[i] = min(4 * ty + i, H + 1) * pitch * CB;
  int col_off[4 * WR + 2];
#pragma unroll
  for (int j = 0; j < 4 * WR + 2; ++j) col_off[j] = min(4 * tx0 + j, W + 1) * CB;

  REAL16 acc_pm[36 * WOB * WR];  // [p][o][r]
  for (int e = 0; e < 36 * WOB * WR; ++e) acc_pm[e] = (REAL16)(0);
  REAL v_pm[WR * 36 * CB];  // [r][p][input lane]

  __global const REAL* ib = NN_IMAGE(in, n);
  __global const REAL* ub = u_gm + u_off + (ocb * cp) * 36 * CB;
  for (int cb = 0; cb < cbs; ++cb) {
    __global const REAL* ip = ib + cb * plane;
    const RINT16 keep = (RINT16)(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15) <
                        (RINT16)((RINT)(C - cb * CB));
    // V = B^T d B per tile, over the 16 input channels of this block (lanes >= C zeroed).
    for (int r = 0; r < WR; ++r)
      wino4_input_tile(ip, row_off, col_off + 4 * r, keep, v_pm + r * 36 * CB);
    // M[p] += V[p] U[p]: per position, 16 channels x WOB blocks x WR tiles of float16 FMAs.
    __global const REAL* uc = ub + (cb * CB) * 36 * CB;
    for (int p = 0; p < 36; ++p) {
      REAL16 a_pm[WOB * WR];
#pragma unroll
      for (int e = 0; e < WOB * WR; ++e) a_pm[e] = acc_pm[p * WOB * WR + e];
#pragma unroll
      for (int cc = 0; cc < CB; ++cc) {
        const REAL16 u0 = vload16(cc * 36 + p, uc);
#if WOB == 2
        const REAL16 u1 = vload16(cc * 36 + p, uc + cp * 36 * CB);
#endif
#pragma unroll
        for (int r = 0; r < WR; ++r) {
          const REAL16 v = (REAL16)(v_pm[(r * 36 + p) * CB + cc]);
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
      const int x = 4 * (tx0 + r);
      if (x >= W) break;
      const int e = o * WR + r;
      // Y = A^T M A: columns first (s[i][j], i = output row), then rows.
      REAL16 s_pm[4][6];
#pragma unroll
      for (int j = 0; j < 6; ++j) {
        WINO4_AT(acc_pm[(0 + j) * WOB * WR + e],
                 acc_pm[(6 + j) * WOB * WR + e],
                 acc_pm[(12 + j) * WOB * WR + e],
                 acc_pm[(18 + j) * WOB * WR + e],
                 acc_pm[(24 + j) * WOB * WR + e],
                 acc_pm[(30 + j) * WOB * WR + e],
                 s_pm[0][j],
                 s_pm[1][j],
                 s_pm[2][j],
                 s_pm[3][j]);
      }
      const int valid = min(4, W - x);
#pragma unroll
      for (int i = 0; i < 4; ++i) {
        const int y = 4 * ty + i;
        if (y >= H) break;
        __global REAL* op = ob + nn_pixel(pitch, y, x);
        REAL16 y_pm[4];
        WINO4_AT(s_pm[i][0],
                 s_pm[i][1],
                 s_pm[i][2],
                 s_pm[i][3],
                 s_pm[i][4],
                 s_pm[i][5],
                 y_pm[0],
                 y_pm[1],
                 y_pm[2],
                 y_pm[3]);
#pragma unroll
        for (int q = 0; q < 4; ++q) y_pm[q] = b + y_pm[q];
        NN_STORE_PIXELS(y_pm, 4, valid, accumulate, op);
      }
    }
  }
}
