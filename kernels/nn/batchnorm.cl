// SPDX-License-Identifier: MIT
// BatchNorm2d (+ optional ReLU) over blocked tensors (docs/algorithm.md section 6; PyTorch
// semantics): per-row mean/M2 partials, a fixed-order Chan combination per channel, the
// normalisation pass, and the backward (row partials of sum g and sum g*xhat, then dx).
// Tensors: t[off + n*img + cb*plane + ((y+1)*PITCH(W) + x+1)*16 + l]. Row partials:
// part[((n*cbs + cb)*H + y)*2 + {0,1}][16]. saved = [mean[0..C), invstd[0..C)].
#include "nn/tensor.clh"

// Work-item (y, cb, n) of a row-partials kernel, global (H, cbs, N): the offset of row y of
// channel block cb within image n, and of its partial pair part[((n*cbs + cb)*H + y)*2 + {0,1}].
typedef struct {
  int n, cb, row, part;
} BnRow;

inline BnRow bn_row(int H, int W) {
  BnRow r;
  const int y = get_global_id(0);
  r.cb = get_global_id(1);
  r.n = get_global_id(2);
  r.row = r.cb * nn_plane(H, W) + nn_pixel(PITCH(W), y, 0);
  r.part = ((r.n * get_global_size(1) + r.cb) * H + y) * 2 * CB;
  return r;
}

// global: (H, cbs, N).
__kernel void bn_row_stats(NN_TENSOR_IN(x), const int H, const int W, NN_ARRAY_OUT(part)) {
  const BnRow r = bn_row(H, W);
  __global const REAL* row = NN_IMAGE(x, r.n) + r.row;
  REAL16 s = (REAL16)(0);
  for (int x = 0; x < W; ++x) s += vload16(x, row);
  const REAL16 mean = s / (REAL)W;
  REAL16 m2 = (REAL16)(0);
  for (int x = 0; x < W; ++x) {
    const REAL16 d = vload16(x, row) - mean;
    m2 = fma(d, d, m2);
  }
  __global REAL* out = part_gm + part_off + r.part;
  vstore16(mean, 0, out);
  vstore16(m2, 1, out);
}

// One work-item per channel c: combines the N*H row partials in order (n, y) with Chan's
// formula, writes saved mean/invstd and updates the running statistics. global: C.
__kernel void bn_finalize_stats(NN_ARRAY_IN(part),
                                const int N,
                                const int H,
                                const int W,
                                const int C,
                                const REAL momentum,
                                const REAL eps,
                                NN_ARRAY_OUT(rmean),
                                NN_ARRAY_OUT(rvar),
                                NN_ARRAY_OUT(saved)) {
  const int c = get_global_id(0);
  if (c >= C) return;
  const int cbs = (C + CB - 1) / CB;
  const int cb = c / CB;
  const int l = c % CB;
  REAL count = (REAL)0;
  REAL mean = (REAL)0;
  REAL m2 = (REAL)0;
  const REAL w = (REAL)W;
  for (int n = 0; n < N; ++n) {
    for (int y = 0; y < H; ++y) {
      __global const REAL* p = part_gm + part_off + ((n * cbs + cb) * H + y) * 2 * CB + l;
      const REAL total = count + w;
      const REAL delta = p[0] - mean;
      mean += delta * (w / total);
      m2 += p[CB] + delta * delta * (count * w / total);
      count = total;
    }
  }
  const REAL var = m2 / count;
  saved_gm[saved_off + c] = mean;
  saved_gm[saved_off + C + c] = (REAL)1 / sqrt(var + eps);
  rmean_gm[rmean_off + c] = ((REAL)1 - momentum) * rmean_gm[rmean_off + c] + momentum * mean;
  rvar_gm[rvar_off + c] =
      ((REAL)1 - momentum) * rvar_gm[rvar_off + c] + momentum * (m2 / (count - (REAL)1));
}

// Per-lane scale = gamma * invstd, shift = beta - mean * scale (0 in padded lanes). With
// from_var, invstd = 1 / sqrt(stat2 + eps) (inference: stat1/stat2 = running mean/var);
// otherwise stat2 holds invstd (training: saved).
inline void bn_scale_shift(__global const REAL* gamma,
                           __global const REAL* beta,
                           __global const REAL* stat1,
                           __global const REAL* stat2,
                           int from_var,
                           REAL eps,
                           int C,
                           int cb,
                           REAL16* scale,
                           REAL16* shift) {
  REAL sc[CB];
  REAL sh[CB];
  for (int l = 0; l < CB; ++l) {
    const int c = cb * CB + l;
    if (c < C) {
      const REAL is = from_var ? (REAL)1 / sqrt(stat2[c] + eps) : stat2[c];
      sc[l] = gamma[c] * is;
      sh[l] = beta[c] - stat1[c] * sc[l];
    } else {
      sc[l] = (REAL)0;
      sh[l] = (REAL)0;
    }
  }
  *scale = vload16(0, sc);
  *shift = vload16(0, sh);
}

// bn_scale_shift of the training statistics saved = [mean[0..C), invstd[0..C)].
inline void bn_saved_scale_shift(__global const REAL* gamma,
                                 __global const REAL* beta,
                                 __global const REAL* saved,
                                 int C,
                                 int cb,
                                 REAL16* scale,
                                 REAL16* shift) {
  bn_scale_shift(gamma, beta, saved, saved + C, 0, (REAL)0, C, cb, scale, shift);
}

// The gradient g through the optional ReLU: 0 where x * scale + shift <= 0.
inline REAL16 bn_relu_grad(int relu, REAL16 g, REAL16 x, REAL16 scale, REAL16 shift) {
  return relu ? select((REAL16)(0), g, fma(x, scale, shift) > (REAL16)(0)) : g;
}

// y = [relu](x * scale + shift). global: (ceil(W/16), H, N*cbs).
__kernel void bn_apply(NN_TENSOR_IN(x),
                       NN_ARRAY_IN(gamma),
                       NN_ARRAY_IN(beta),
                       NN_ARRAY_IN(stat1),
                       NN_ARRAY_IN(stat2),
                       const int from_var,
                       const REAL eps,
                       const int relu,
                       NN_TENSOR_OUT(y),
                       const int C,
                       const int H,
                       const int W) {
  const NnSegment s = nn_segment(nn_blocks(C), H, W);
  REAL16 scale, shift;
  bn_scale_shift(gamma_gm + gamma_off,
                 beta_gm + beta_off,
                 stat1_gm + stat1_off,
                 stat2_gm + stat2_off,
                 from_var,
                 eps,
                 C,
                 s.cb,
                 &scale,
                 &shift);
  __global const REAL* xp = NN_IMAGE(x, s.n) + s.pix;
  __global REAL* yp = NN_IMAGE(y, s.n) + s.pix;
  for (int i = 0; i < s.count; ++i) {
    REAL16 v = fma(vload16(i, xp), scale, shift);
    if (relu) v = fmax(v, (REAL16)(0));
    vstore16(v, i, yp);
  }
}

// Parameters of the backward kernels: input x, output gradient dy, gamma, beta, saved.
#define BN_BWD_INPUT_PARAMS \
  NN_TENSOR_IN(x), NN_TENSOR_IN(dy), NN_ARRAY_IN(gamma), NN_ARRAY_IN(beta), NN_ARRAY_IN(saved)

// Row partials of sum g and sum g*xhat with g = dy masked by the ReLU (recomputed from x).
// global: (H, cbs, N).
__kernel void bn_bwd_row(BN_BWD_INPUT_PARAMS,
                         const int relu,
                         const int C,
                         const int H,
                         const int W,
                         NN_ARRAY_OUT(part)) {
  saved_gm += saved_off;
  const BnRow r = bn_row(H, W);
  REAL16 scale, shift;
  bn_saved_scale_shift(gamma_gm + gamma_off, beta_gm + beta_off, saved_gm, C, r.cb, &scale, &shift);
  // xhat = x * invstd - mean * invstd: the same scale/shift with gamma = 1, beta = 0.
  REAL mi[CB];
  REAL iv[CB];
  for (int l = 0; l < CB; ++l) {
    const int c = r.cb * CB + l;
    iv[l] = c < C ? saved_gm[C + c] : (REAL)0;
    mi[l] = c < C ? -saved_gm[c] * iv[l] : (REAL)0;
  }
  const REAL16 inv = vload16(0, iv);
  const REAL16 zero_shift = vload16(0, mi);
  __global const REAL* xp = NN_IMAGE(x, r.n) + r.row;
  __global const REAL* dp = NN_IMAGE(dy, r.n) + r.row;
  REAL16 sg = (REAL16)(0);
  REAL16 sgx = (REAL16)(0);
  for (int x = 0; x < W; ++x) {
    const REAL16 xv = vload16(x, xp);
    const REAL16 g = bn_relu_grad(relu, vload16(x, dp), xv, scale, shift);
    sg += g;
    sgx = fma(g, fma(xv, inv, zero_shift), sgx);
  }
  __global REAL* out = part_gm + part_off + r.part;
  vstore16(sg, 0, out);
  vstore16(sgx, 1, out);
}

// dbeta[c] = sum g, dgamma[c] = sum g*xhat over the rows in order. global: C.
__kernel void bn_bwd_finalize(NN_ARRAY_IN(part),
                              const int rows_per_block,
                              const int N,
                              const int C,
                              NN_ARRAY_OUT(dgamma),
                              NN_ARRAY_OUT(dbeta)) {
  const int c = get_global_id(0);
  if (c >= C) return;
  const int cbs = nn_blocks(C);
  REAL sg = (REAL)0;
  REAL sgx = (REAL)0;
  for (int n = 0; n < N; ++n) {
    __global const REAL* p =
        part_gm + part_off + ((n * cbs + c / CB) * rows_per_block) * 2 * CB + c % CB;
    sg = nn_add_strided(sg, p, 2 * CB, rows_per_block);
    sgx = nn_add_strided(sgx, p + CB, 2 * CB, rows_per_block);
  }
  dgamma_gm[dgamma_off + c] = sgx;
  dbeta_gm[dbeta_off + c] = sg;
}

// dx (+)= gamma * invstd / M * (M * g - dbeta - xhat * dgamma). global: (ceil(W/16), H, N*cbs).
__kernel void bn_bwd_apply(BN_BWD_INPUT_PARAMS,
                           NN_ARRAY_IN(dgamma),
                           NN_ARRAY_IN(dbeta),
                           const int relu,
                           const int accumulate,
                           NN_TENSOR_OUT(dx),
                           const int N,
                           const int C,
                           const int H,
                           const int W) {
  gamma_gm += gamma_off;
  saved_gm += saved_off;
  dgamma_gm += dgamma_off;
  dbeta_gm += dbeta_off;
  const NnSegment s = nn_segment(nn_blocks(C), H, W);
  const int cb = s.cb;
  REAL16 scale, shift;
  bn_saved_scale_shift(gamma_gm, beta_gm + beta_off, saved_gm, C, cb, &scale, &shift);
  const REAL m = (REAL)N * (REAL)H * (REAL)W;
  REAL k1[CB], k2[CB], k3[CB], k4[CB];
  for (int l = 0; l < CB; ++l) {
    const int c = cb * CB + l;
    if (c < C) {
      const REAL is = saved_gm[C + c];
      k1[l] = gamma_gm[c] * is / m;  // common factor
      k2[l] = dbeta_gm[c];
      k3[l] = dgamma_gm[c] * is;  // xhat * dgamma = (x - mean) * is * dgamma
      k4[l] = -saved_gm[c] * is * dgamma_gm[c];
    } else {
      k1[l] = k2[l] = k3[l] = k4[l] = (REAL)0;
    }
  }
  const REAL16 f = vload16(0, k1), db = vload16(0, k2), a = vload16(0, k3), b = vload16(0, k4);
  __global const REAL* xp = NN_IMAGE(x, s.n) + s.pix;
  __global const REAL* dp = NN_IMAGE(dy, s.n) + s.pix;
  __global REAL* op = NN_IMAGE(dx, s.n) + s.pix;
  for (int i = 0; i < s.count; ++i) {
    const REAL16 xv = vload16(i, xp);
    const REAL16 g = bn_relu_grad(relu, vload16(i, dp), xv, scale, shift);
    REAL16 v = f * (m * g - db - fma(xv, a, b));
    if (accumulate) v += vload16(i, op);
    vstore16(v, i, op);
  }
}
