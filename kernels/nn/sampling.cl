// SPDX-License-Identifier: MIT
// Bilinear sampling of a 1-channel map at keypoints and its transpose (NeSS(k_i),
// docs/algorithm.md sections 1 and 7). Pixel (col i, row j) is the point (i + 0.5, j + 0.5); the
// map is 0 outside the image. map: m[off + n*img + ((y+1)*PITCH(W) + x+1)*16] (lane 0);
// keypoints kp[kp_off + (n*K + k)*2 + {0: x, 1: y}]; values v[v_off + n*K + k].
#include "nn/tensor.clh"

// Calls BODY(index, weight) for the in-image taps of the sample at (px, py).
#define NN_FOR_EACH_TAP(px, py, H, W, pitch, BODY)                                            \
  {                                                                                           \
    const REAL u_ = (px) - (REAL)0.5;                                                         \
    const REAL v_ = (py) - (REAL)0.5;                                                         \
    const REAL fx_ = floor(u_);                                                               \
    const REAL fy_ = floor(v_);                                                               \
    const REAL ax_ = u_ - fx_;                                                                \
    const REAL ay_ = v_ - fy_;                                                                \
    const int x0_ = (int)fx_;                                                                 \
    const int y0_ = (int)fy_;                                                                 \
    for (int t_ = 0; t_ < 4; ++t_) {                                                          \
      const int xx_ = x0_ + (t_ & 1);                                                         \
      const int yy_ = y0_ + (t_ >> 1);                                                        \
      if (xx_ >= 0 && xx_ < (W) && yy_ >= 0 && yy_ < (H)) {                                   \
        const REAL w_ = ((t_ & 1) ? ax_ : (REAL)1 - ax_) * ((t_ >> 1) ? ay_ : (REAL)1 - ay_); \
        const int e_ = ((yy_ + 1) * (pitch) + xx_ + 1) * CB;                                  \
        BODY(e_, w_);                                                                         \
      }                                                                                       \
    }                                                                                         \
  }

// global: N*K (rounded up; guarded by total).
__kernel void nn_sample_bilinear(NN_TENSOR_IN(map),
                                 const int H,
                                 const int W,
                                 NN_ARRAY_IN(kp),
                                 const int K,
                                 const int total,
                                 NN_ARRAY_OUT(v)) {
  const int e = get_global_id(0);
  if (e >= total) return;
  const int n = e / K;
  const int pitch = PITCH(W);
  __global const REAL* mp = NN_IMAGE(map, n);
  const REAL px = kp_gm[kp_off + 2 * e];
  const REAL py = kp_gm[kp_off + 2 * e + 1];
  REAL s = (REAL)0;
  // Out-of-range or non-finite coordinates contribute nothing.
  if (fabs(px) < (REAL)1e7 && fabs(py) < (REAL)1e7) {
#define NN_GATHER(idx, wt) s = fma((wt), mp[idx], s)
    NN_FOR_EACH_TAP(px, py, H, W, pitch, NN_GATHER)
#undef NN_GATHER
  }
  v_gm[v_off + e] = s;
}

// dmap[n] += sum_k weight * dv[n][k] in the order k = 0..K-1 (dmap zeroed by the launcher).
// One work-item per image: deterministic without atomics. global: N.
__kernel void nn_sample_bilinear_transpose(NN_ARRAY_IN(dv),
                                           NN_ARRAY_IN(kp),
                                           const int K,
                                           const int N,
                                           NN_TENSOR_OUT(map),
                                           const int H,
                                           const int W) {
  const int n = get_global_id(0);
  if (n >= N) return;
  const int pitch = PITCH(W);
  __global REAL* mp = NN_IMAGE(map, n);
  for (int k = 0; k < K; ++k) {
    const int e = n * K + k;
    const REAL px = kp_gm[kp_off + 2 * e];
    const REAL py = kp_gm[kp_off + 2 * e + 1];
    const REAL g = dv_gm[dv_off + e];
    if (fabs(px) < (REAL)1e7 && fabs(py) < (REAL)1e7) {
#define NN_SCATTER(idx, wt) mp[idx] = fma((wt), g, mp[idx])
      NN_FOR_EACH_TAP(px, py, H, W, pitch, NN_SCATTER)
#undef NN_SCATTER
    }
  }
}
