// SPDX-License-Identifier: MIT
// Elementwise operations on blocked tensors (ReLU, the output clamp [0, 32] of docs/algorithm.md
// section 6, their gradients, accumulation, zeroing), interior elements only; padded channel
// lanes are written 0. Tensors: t[off + n*img + cb*plane + ((y+1)*PITCH(W) + x+1)*16 + l].
// op: 0 out = max(a, 0); 1 out = a > 0 ? b : 0; 2 out = clamp(a, lo, hi);
//     3 out = lo <= a <= hi ? b : 0; 4 out = out + a; 5 out = 0.
#include "nn/real.clh"

// global: (ceil(W/16), H, N*cbs).
__kernel void nn_elementwise(const int op,
                             __global const REAL* a_gm,
                             const int a_off,
                             const int a_img,
                             __global const REAL* b_gm,
                             const int b_off,
                             const int b_img,
                             __global REAL* out_gm,
                             const int out_off,
                             const int out_img,
                             const REAL lo,
                             const REAL hi,
                             const int C,
                             const int H,
                             const int W) {
  const int x0 = get_global_id(0) * 16;
  const int y = get_global_id(1);
  const int cbs = (C + CB - 1) / CB;
  const int n = get_global_id(2) / cbs;
  const int cb = get_global_id(2) % cbs;
  const int pitch = PITCH(W);
  const int pix = cb * (H + 2) * pitch * CB + ((y + 1) * pitch + x0 + 1) * CB;
  __global const REAL* ap = a_gm + a_off + n * a_img + pix;
  __global const REAL* bp = b_gm + b_off + n * b_img + pix;
  __global REAL* op_gm = out_gm + out_off + n * out_img + pix;
  const REAL16 mask = nn_lane_mask(C - cb * CB);
  const int count = min(16, W - x0);
  const REAL16 zero = (REAL16)(0);
  for (int i = 0; i < count; ++i) {
    REAL16 v;
    switch (op) {
      case 0:
        v = fmax(vload16(i, ap), zero);
        break;
      case 1:
        v = select(zero, vload16(i, bp), vload16(i, ap) > zero);
        break;
      case 2:
        v = clamp(vload16(i, ap), (REAL16)(lo), (REAL16)(hi));
        break;
      case 3: {
        const REAL16 a = vload16(i, ap);
        v = select(zero, vload16(i, bp), (a >= (REAL16)(lo)) & (a <= (REAL16)(hi)));
        break;
      }
      case 4:
        v = vload16(i, op_gm) + vload16(i, ap);
        break;
      default:
        v = zero;
        break;
    }
    vstore16(v * mask, i, op_gm);
  }
}
