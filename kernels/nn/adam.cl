// SPDX-License-Identifier: MIT
// Adam, PyTorch semantics (docs/algorithm.md section 7): per element i of flat arrays
// p[p_off + i], g[g_off + i], m[m_off + i], v[v_off + i]:
//   g += wd * p; m = b1 m + (1 - b1) g; v = b2 v + (1 - b2) g^2;
//   p -= step_size * m / (sqrt(v) / bc2_sqrt + eps), step_size = lr / (1 - b1^t),
//   bc2_sqrt = sqrt(1 - b2^t); these and 1 - b1, 1 - b2 are computed on the host in double
//   (as PyTorch does with Python floats: 1 - 0.999f in fp32 would be off by 1.3e-5).
#include "nn/tensor.clh"

__kernel void nn_adam(NN_ARRAY_OUT(p),
                      NN_ARRAY_IN(g),
                      NN_ARRAY_OUT(m),
                      NN_ARRAY_OUT(v),
                      const int count,
                      const REAL b1,
                      const REAL b2,
                      const REAL one_minus_b1,
                      const REAL one_minus_b2,
                      const REAL step_size,
                      const REAL bc2_sqrt,
                      const REAL eps,
                      const REAL wd) {
  const int i = get_global_id(0);
  if (i >= count) return;
  REAL p = p_gm[p_off + i];
  REAL g = g_gm[g_off + i];
  if (wd != (REAL)0) g = fma(wd, p, g);
  const REAL m = b1 * m_gm[m_off + i] + one_minus_b1 * g;
  const REAL v = b2 * v_gm[v_off + i] + one_minus_b2 * g * g;
  m_gm[m_off + i] = m;
  v_gm[v_off + i] = v;
  const REAL denom = sqrt(v) / bc2_sqrt + eps;
  p_gm[p_off + i] = p - step_size * (m / denom);
}
