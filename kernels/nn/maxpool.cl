// SPDX-License-Identifier: MIT
// Max-pool 2x2, stride 2, floor (docs/algorithm.md section 6), with the window argmax k = 2*dy + dx
// (first maximum on ties) and its backward as a gather (no atomics, every dx element written).
// Tensors: t[off + n*img + cb*plane + ((y+1)*PITCH(W) + x+1)*16 + l]; argmax (uchar):
// am[am_off + (((n*cbs + cb)*Ho + yo)*Wo + xo)*16 + l].
#include "nn/real.clh"

// global: (ceil(Wo/8), Ho, N*cbs).
__kernel void maxpool2x2_fwd(__global const REAL* x_gm,
                             const int x_off,
                             const int x_img,
                             __global REAL* y_gm,
                             const int y_off,
                             const int y_img,
                             __global uchar* am_gm,
                             const int am_off,
                             const int cbs,
                             const int H,
                             const int W) {
  const int xo0 = get_global_id(0) * 8;
  const int yo = get_global_id(1);
  const int n = get_global_id(2) / cbs;
  const int cb = get_global_id(2) % cbs;
  const int Ho = H / 2;
  const int Wo = W / 2;
  const int pitch = PITCH(W);
  const int opitch = PITCH(Wo);
  __global const REAL* xp = x_gm + x_off + n * x_img + cb * (H + 2) * pitch * CB;
  __global REAL* yp = y_gm + y_off + n * y_img + cb * (Ho + 2) * opitch * CB;
  const int count = min(8, Wo - xo0);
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
    vstore16(best, (yo + 1) * opitch + xo + 1, yp);
    vstore16(convert_uchar16(idx), ((n * cbs + cb) * Ho + yo) * Wo + xo, am_gm + am_off);
  }
}

// dx (+)= dy at the argmax of each window, 0 elsewhere. global: (ceil(W/16), H, N*cbs).
__kernel void maxpool2x2_bwd(__global const REAL* dy_gm,
                             const int dy_off,
                             const int dy_img,
                             __global const uchar* am_gm,
                             const int am_off,
                             __global REAL* dx_gm,
                             const int dx_off,
                             const int dx_img,
                             const int cbs,
                             const int accumulate,
                             const int H,
                             const int W) {
  const int x0 = get_global_id(0) * 16;
  const int y = get_global_id(1);
  const int n = get_global_id(2) / cbs;
  const int cb = get_global_id(2) % cbs;
  const int Ho = H / 2;
  const int Wo = W / 2;
  const int pitch = PITCH(W);
  const int opitch = PITCH(Wo);
  __global const REAL* dp = dy_gm + dy_off + n * dy_img + cb * (Ho + 2) * opitch * CB;
  __global REAL* op = dx_gm + dx_off + n * dx_img + cb * (H + 2) * pitch * CB;
  const int count = min(16, W - x0);
  const int yo = y / 2;
  for (int i = 0; i < count; ++i) {
    const int x = x0 + i;
    const int xo = x / 2;
    REAL16 g = (REAL16)(0);
    if (yo < Ho && xo < Wo) {
      const RINT16 am =
          NN_CAT(convert_, RINT16)(vload16(((n * cbs + cb) * Ho + yo) * Wo + xo, am_gm + am_off));
      const RINT k = (RINT)((y & 1) * 2 + (x & 1));
      g = select(g, vload16((yo + 1) * opitch + xo + 1, dp), am == (RINT16)(k));
    }
    const int e = (y + 1) * pitch + x + 1;
    if (accumulate) g += vload16(e, op);
    vstore16(g, e, op);
  }
}
