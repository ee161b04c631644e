// SPDX-License-Identifier: MIT
// Masked regression loss of docs/algorithm.md section 7 and its gradient, in one work-item (fixed
// order): L_n = 0.5 sum_i m_i (v_i - t_i)^2 / sum_i m_i over images with sum_i m_i > 0,
// L = mean of those L_n. v, t, m, dv: [off + n*K + k]; loss: [L, counted, L_0 .. L_{N-1}].
// counted_all > 0 (data-parallel training): the images counted over all ranks' batches, which
// then divides this rank's sum of L_n (its part of the whole batch's L) and the gradient.
#include "nn/tensor.clh"

__kernel void nn_masked_loss(NN_ARRAY_IN(v),
                             NN_ARRAY_IN(t),
                             NN_ARRAY_IN(m),
                             const int N,
                             const int K,
                             const int counted_all,
                             NN_ARRAY_OUT(loss),
                             NN_ARRAY_OUT(dv)) {
  if (get_global_id(0) != 0) return;
  int counted = 0;
  for (int n = 0; n < N; ++n) {
    REAL sm = (REAL)0;
    for (int k = 0; k < K; ++k) sm += m_gm[m_off + n * K + k];
    if (sm > (REAL)0) ++counted;
  }
  if (counted_all > 0) counted = counted_all;
  REAL total = (REAL)0;
  for (int n = 0; n < N; ++n) {
    REAL sm = (REAL)0;
    REAL se = (REAL)0;
    for (int k = 0; k < K; ++k) {
      const int e = n * K + k;
      const REAL d = v_gm[v_off + e] - t_gm[t_off + e];
      sm += m_gm[m_off + e];
      se = fma(m_gm[m_off + e] * d, d, se);
    }
    REAL ln = (REAL)0;
    if (sm > (REAL)0) {
      ln = (REAL)0.5 * se / sm;
      total += ln;
    }
    loss_gm[loss_off + 2 + n] = ln;
    const REAL scale = sm > (REAL)0 ? (REAL)1 / (sm * (REAL)counted) : (REAL)0;
    for (int k = 0; k < K; ++k) {
      const int e = n * K + k;
      dv_gm[dv_off + e] = m_gm[m_off + e] * (v_gm[v_off + e] - t_gm[t_off + e]) * scale;
    }
  }
  loss_gm[loss_off] = counted > 0 ? total / (REAL)counted : (REAL)0;
  loss_gm[loss_off + 1] = (REAL)counted;
}
