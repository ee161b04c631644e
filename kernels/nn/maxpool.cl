// SPDX-License-Identifier: MIT
// Max-pool 2x2, stride 2, floor (docs/algorithm.md section 6), with the window argmax k = 2*dy + dx
// (first maximum on ties) and its backward as a gather (no atomics, every dx element written).
// Tensors: t[off + n*img + cb*plane + ((y+1)*PITCH(W) + x+1)*16 + l]; argmax (uchar):
// am[am_off + (((n*cbs + cb)*Ho + yo)*Wo + xo)*16 + l].
#include "nn/tensor.clh"

// Channel block cb of image n (from get_global_id(2) over cbs blocks) of an H x W input and its
// Ho x Wo output; the element offsets of the two block planes and the argmax block.
typedef struct {
  int n, cb, Ho, Wo, pitch, opitch, in_block, out_block, am_block;
} MaxpoolBlock;

inline MaxpoolBlock maxpool_block(int cbs, int H, int W) {
  MaxpoolBlock b;
  b.n = get_global_id(2) / cbs;
  b.cb = get_global_id(2) % cbs;
  b.Ho = H / 2;
  b.Wo = W / 2;
  b.pitch = PITCH(W);
  b.opitch = PITCH(b.Wo);
  b.in_block = b.cb * nn_plane(H, W);
  b.out_block = b.cb * nn_plane(b.Ho, b.Wo);
  b.am_block = (b.n * cbs + b.cb) * b.Ho * b.Wo * CB;
  return b;
}

// global: (ceil(Wo/8), Ho, N*cbs).
__kernel void maxpool2x2_fwd(NN_TENSOR_IN(x),
                             NN_TENSOR_OUT(y),
                             __global uchar* am_gm,
                             const int am_off,
                             const int cbs,
                             const int H,
                             const int W) {
  const int xo0 = get_global_id(0) * 8;
  const int yo = get_global_id(1);
  const MaxpoolBlock b = maxpool_block(cbs, H, W);
  const int pitch = b.pitch;
  __global const REAL* xp = NN_IMAGE(x, b.n) + b.in_block;
  __global REAL* yp = NN_IMAGE(y, b.n) + b.out_block;
  __global uchar* ap = am_gm + am_off + b.am_block;
  const int count = min(8, b.Wo - xo0);
  for (int i = 0; i < count; ++i) {
    const int xo = xo0 + i;
    REAL16 best = vload16((2 * yo + 1) * pitch + 2 * xo + 1, xp);
    RINT16 idx = (RINT16)(0);
    for (int k = 1; k < 4; ++k) {
      const REAL16 v = vload16((2 * yo + k / 2 + 1) * pitch + 2 * xo + k % 2 + 1, xp);
      const RINT16 better = v > best;
      best = select(best, v, better);
      idx = select(idx, (RINT16)((RINT)k), better);
    }
    vstore16(best, (yo + 1) * b.opitch + xo + 1, yp);
    vstore16(convert_uchar16(idx), yo * b.Wo + xo, ap);
  }
}

// dx (+)= dy at the argmax of each window, 0 elsewhere. global: (ceil(W/16), H, N*cbs).
__kernel void maxpool2x2_bwd(NN_TENSOR_IN(dy),
                             __global const uchar* am_gm,
                             const int am_off,
                             NN_TENSOR_OUT(dx),
                             const int cbs,
                             const int accumulate,
                             const int H,
                             const int W) {
  const int x0 = get_global_id(0) * 16;
  const int y = get_global_id(1);
  const MaxpoolBlock b = maxpool_block(cbs, H, W);
  __global const REAL* dp = NN_IMAGE(dy, b.n) + b.out_block;
  __global const uchar* ap = am_gm + am_off + b.am_block;
  __global REAL* op = NN_IMAGE(dx, b.n) + b.in_block;
  const int count = min(16, W - x0);
  const int yo = y / 2;
  for (int i = 0; i < count; ++i) {
    const int x = x0 + i;
    const int xo = x / 2;
    REAL16 g = (REAL16)(0);
    if (yo < b.Ho && xo < b.Wo) {
      const RINT16 am = NN_CAT(convert_, RINT16)(vload16(yo * b.Wo + xo, ap));
      const RINT k = (RINT)((y & 1) * 2 + (x & 1));
      g = select(g, vload16((yo + 1) * b.opitch + xo + 1, dp), am == (RINT16)(k));
    }
    const int e = (y + 1) * b.pitch + x + 1;
    if (accumulate) g += vload16(e, op);
    vstore16(g, e, op);
  }
}
