// SPDX-License-Identifier: MIT
// Device fp32 peak probe for benchmarks (docs/engine.md section 1.1): each work-item runs 8
// independent float16 FMA chains of `iters` steps and stores their sum to out[gid] (float16),
// so a benchmark can report kernel GFLOP/s as a fraction of what the device delivers now.
__kernel void fma_peak(__global float16* out_gm, const int iters, const float a) {
  const int gid = get_global_id(0);
  float16 acc[8];
  for (int k = 0; k < 8; ++k) acc[k] = (float16)(gid + k);
  const float16 m = (float16)(a);
  const float16 b = (float16)(1e-7f);
  for (int i = 0; i < iters; ++i) {
#pragma unroll
    for (int k = 0; k < 8; ++k) acc[k] = fma(acc[k], m, b);
  }
  out_gm[gid] = acc[0] + acc[1] + acc[2] + acc[3] + acc[4] + acc[5] + acc[6] + acc[7];
}
