// SPDX-License-Identifier: MIT
// BatchNorm2d (+ optional ReLU) over blocked tensors (docs/algorithm.md section 6; PyTorch
// semantics): per-row mean/M2 partials, a fixed-order Chan combination per channel, the
// normalisation pass, and the backward (row partials of sum g and sum g*xhat, then dx).
// Tensors: t[off + n*img + cb*plane + ((y+1)*PITCH(W) + x+1)*16 + l]. Row partials:
// part[((n*cbs + cb)*H + y)*2 + {0,1}][16]. saved = [mean[0..C), invstd[0..C)].
#include "nn/real.clh"

// global: (H, cbs, N).
__kernel void bn_row_stats(__global const REAL* x_gm,
                           const int x_off,
                           const int x_img,
                           const int H,
                           const int W,
                           __global REAL* part_gm,
                           const int part_off) {
  const int y = get_global_id(0);
  const int cb = get_global_id(1);
  const int n = get_global_id(2);
  const int cbs = get_global_size(1);
  const int pitch = PITCH(W);
  __global const REAL* row =
      x_gm + x_off + n * x_img + cb * (H + 2) * pitch * CB + ((y + 1) * pitch + 1) * CB;
  REAL16 s = (REAL16)(0);
  for (int x = 0; x < W; ++x) s += vload16(x, row);
  const REAL16 mean = s / (REAL)W;
  REAL16 m2 = (REAL16)(0);
  for (int x = 0; x < W; ++x) {
    const REAL16 d = vload16(x, row) - mean;
    m2 = fma(d, d, m2);
  }
  __global REAL* out = part_gm + part_off + ((n * cbs + cb) * H + y) * 2 * CB;
  vstore16(mean, 0, out);
  vstore16(m2, 1, out);
}

// One work-item per channel c: combines the N*H row partials in order (n, y) with Chan's
// formula, writes saved mean/invstd and updates the running statistics. global: C.
__kernel void bn_finalize_stats(__global const REAL* part_gm,
                                const int part_off,
                                const int N,
                                const int H,
                                const int W,
                                const int C,
                                const REAL momentum,
                                const REAL eps,
                                __global REAL* rmean_gm,
                                const int rmean_off,
                                __global REAL* rvar_gm,
                                const int rvar_off,
                                __global REAL* saved_gm,
                                const int saved_off) {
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

// y = [relu](x * scale + shift). global: (ceil(W/16), H, N*cbs).
__kernel void bn_apply(__global const REAL* x_gm,
                       const int x_off,
                       const int x_img,
                       __global const REAL* gamma_gm,
                       const int gamma_off,
                       __global const REAL* beta_gm,
                       const int beta_off,
                       __global const REAL* stat1_gm,
                       const int stat1_off,
                       __global const REAL* stat2_gm,
                       const int stat2_off,
                       const int from_var,
                       const REAL eps,
                       const int relu,
                       __global REAL* y_gm,
                       const int y_off,
                       const int y_img,
                       const int C,
                       const int H,
                       const int W) {
  gamma_gm += gamma_off;
  beta_gm += beta_off;
  stat1_gm += stat1_off;
  stat2_gm += stat2_off;

  const int x0 = get_global_id(0) * 16;
  const int yy = get_global_id(1);
  const int cbs = (C + CB - 1) / CB;
  const int n = get_global_id(2) / cbs;
  const int cb = get_global_id(2) % cbs;
  REAL16 scale, shift;
  bn_scale_shift(gamma_gm, beta_gm, stat1_gm, stat2_gm, from_var, eps, C, cb, &scale, &shift);
  const int pitch = PITCH(W);
  const int pix = cb * (H + 2) * pitch * CB + ((yy + 1) * pitch + x0 + 1) * CB;
  __global const REAL* xp = x_gm + x_off + n * x_img + pix;
  __global REAL* yp = y_gm + y_off + n * y_img + pix;
  const int count = min(16, W - x0);
  for (int i = 0; i < count; ++i) {
    REAL16 v = fma(vload16(i, xp), scale, shift);
    if (relu) v = fmax(v, (REAL16)(0));
    vstore16(v, i, yp);
  }
}

// Row partials of sum g and sum g*xhat with g = dy masked by the ReLU (recomputed from x).
// global: (H, cbs, N).
__kernel void bn_bwd_row(__global const REAL* x_gm,
                         const int x_off,
                         const int x_img,
                         __global const REAL* dy_gm,
                         const int dy_off,
                         const int dy_img,
                         __global const REAL* gamma_gm,
                         const int gamma_off,
                         __global const REAL* beta_gm,
                         const int beta_off,
                         __global const REAL* saved_gm,
                         const int saved_off,
                         const int relu,
                         const int C,
                         const int H,
                         const int W,
                         __global REAL* part_gm,
                         const int part_off) {
  gamma_gm += gamma_off;
  beta_gm += beta_off;
  saved_gm += saved_off;

  const int y = get_global_id(0);
  const int cb = get_global_id(1);
  const int n = get_global_id(2);
  const int cbs = get_global_size(1);
  REAL16 scale, shift, zero_shift, inv;
  bn_scale_shift(gamma_gm, beta_gm, saved_gm, saved_gm + C, 0, (REAL)0, C, cb, &scale, &shift);
  // xhat = x * invstd - mean * invstd: the same scale/shift with gamma = 1, beta = 0.
  REAL mi[CB];
  REAL iv[CB];
  for (int l = 0; l < CB; ++l) {
    const int c = cb * CB + l;
    iv[l] = c < C ? saved_gm[C + c] : (REAL)0;
    mi[l] = c < C ? -saved_gm[c] * iv[l] : (REAL)0;
  }
  inv = vload16(0, iv);
  zero_shift = vload16(0, mi);
  const int pitch = PITCH(W);
  const int pix = cb * (H + 2) * pitch * CB + ((y + 1) * pitch + 1) * CB;
  __global const REAL* xp = x_gm + x_off + n * x_img + pix;
  __global const REAL* dp = dy_gm + dy_off + n * dy_img + pix;
  REAL16 sg = (REAL16)(0);
  REAL16 sgx = (REAL16)(0);
  for (int x = 0; x < W; ++x) {
    const REAL16 xv = vload16(x, xp);
    REAL16 g = vload16(x, dp);
    if (relu) g = select((REAL16)(0), g, fma(xv, scale, shift) > (REAL16)(0));
    sg += g;
    sgx = fma(g, fma(xv, inv, zero_shift), sgx);
  }
  __global REAL* out = part_gm + part_off + ((n * cbs + cb) * H + y) * 2 * CB;
  vstore16(sg, 0, out);
  vstore16(sgx, 1, out);
}

// dbeta[c] = sum g, dgamma[c] = sum g*xhat over the rows in order. global: C.
__kernel void bn_bwd_finalize(__global const REAL* part_gm,
                              const int part_off,
                              const int rows_per_block,
                              const int N,
                              const int C,
                              __global REAL* dgamma_gm,
                              const int dgamma_off,
                              __global REAL* dbeta_gm,
                              const int dbeta_off) {
  const int c = get_global_id(0);
  if (c >= C) return;
  const int cbs = (C + CB - 1) / CB;
  REAL sg = (REAL)0;
  REAL sgx = (REAL)0;
  for (int n = 0; n < N; ++n) {
    __global const REAL* p =
        part_gm + part_off + ((n * cbs + c / CB) * rows_per_block) * 2 * CB + c % CB;
    for (int y = 0; y < rows_per_block; ++y) {
      sg += p[y * 2 * CB];
      sgx += p[y * 2 * CB + CB];
    }
  }
  dgamma_gm[dgamma_off + c] = sgx;
  dbeta_gm[dbeta_off + c] = sg;
}

// dx (+)= gamma * invstd / M * (M * g - dbeta - xhat * dgamma). global: (ceil(W/16), H, N*cbs).
__kernel void bn_bwd_apply(__global const REAL* x_gm,
                           const int x_off,
                           const int x_img,
                           __global const REAL* dy_gm,
                           const int dy_off,
                           const int dy_img,
                           __global const REAL* gamma_gm,
                           const int gamma_off,
                           __global const REAL* beta_gm,
                           const int beta_off,
                           __global const REAL* saved_gm,
                           const int saved_off,
                           __global const REAL* dgamma_gm,
                           const int dgamma_off,
                           __global const REAL* dbeta_gm,
                           const int dbeta_off,
                           const int relu,
                           const int accumulate,
                           __global REAL* dx_gm,
                           const int dx_off,
                           const int dx_img,
                           const int N,
                           const int C,
                           const int H,
                           const int W) {
  gamma_gm += gamma_off;
  beta_gm += beta_off;
  saved_gm += saved_off;
  dgamma_gm += dgamma_off;
  dbeta_gm += dbeta_off;

  const int x0 = get_global_id(0) * 16;
  const int yy = get_global_id(1);
  const int cbs = (C + CB - 1) / CB;
  const int n = get_global_id(2) / cbs;
  const int cb = get_global_id(2) % cbs;
  REAL16 scale, shift;
  bn_scale_shift(gamma_gm, beta_gm, saved_gm, saved_gm + C, 0, (REAL)0, C, cb, &scale, &shift);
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
  const int pitch = PITCH(W);
  const int pix = cb * (H + 2) * pitch * CB + ((yy + 1) * pitch + x0 + 1) * CB;
  __global const REAL* xp = x_gm + x_off + n * x_img + pix;
  __global const REAL* dp = dy_gm + dy_off + n * dy_img + pix;
  __global REAL* op = dx_gm + dx_off + n * dx_img + pix;
  const int count = min(16, W - x0);
  for (int i = 0; i < count; ++i) {
    const REAL16 xv = vload16(i, xp);
    REAL16 g = vload16(i, dp);
    if (relu) g = select((REAL16)(0), g, fma(xv, scale, shift) > (REAL16)(0));
    REAL16 v = f * (m * g - db - fma(xv, a, b));
    if (accumulate) v += vload16(i, op);
    vstore16(v, i, op);
  }
}
