// SPDX-License-Identifier: MIT
// Elementwise operations on blocked tensors (ReLU, the output clamp [0, 32] of docs/algorithm.md
// section 6, their gradients, accumulation, zeroing), interior elements only; padded channel
// lanes are written 0. Tensors: t[off + n*img + cb*plane + ((y+1)*PITCH(W) + x+1)*16 + l].
// op: 0 out = max(a, 0); 1 out = a > 0 ? b : 0; 2 out = clamp(a, lo, hi);
//     3 out = lo <= a <= hi ? b : 0; 4 out = out + a; 5 out = 0.
#include "nn/tensor.clh"

// global: (ceil(W/16), H, N*cbs).
__kernel void nn_elementwise(const int op,
                             NN_TENSOR_IN(a),
                             NN_TENSOR_IN(b),
                             NN_TENSOR_OUT(out),
                             const REAL lo,
                             const REAL hi,
                             const int C,
                             const int H,
                             const int W) {
  const NnSegment s = nn_segment(nn_blocks(C), H, W);
  __global const REAL* ap = NN_IMAGE(a, s.n) + s.pix;
  __global const REAL* bp = NN_IMAGE(b, s.n) + s.pix;
  __global REAL* op_gm = NN_IMAGE(out, s.n) + s.pix;
  const REAL16 mask = nn_lane_mask(C - s.cb * CB);
  const REAL16 zero = (REAL16)(0);
  for (int i = 0; i < s.count; ++i) {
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
