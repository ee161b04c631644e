// SPDX-License-Identifier: MIT
// Weight repacking and the fixed-order reduction of row-split weight-gradient partials, shared
// by the 3x3 convolution (T = 9 taps, canonical w[((oc*C + c)*9 + t)]) and the 2x2 transposed
// convolution (T = 4 taps, canonical w[((c*OC + oc)*4 + t)]) (docs/algorithm.md section 6).
// Packed forward:  p[((ocb*C + c)*T + t)*16 + l] = w(oc = 16*ocb + l, c, t), 0 for oc >= OC.
// Packed backward: p[((cb*OC + oc)*T + t)*16 + l] = w(oc, c = 16*cb + l, flip ? T-1-t : t).
#include "nn/tensor.clh"

inline int canonical_index(int oc, int c, int t, int C, int OC, int T, int oc_major) {
  return oc_major ? (oc * C + c) * T + t : (c * OC + oc) * T + t;
}

// global: packed element count (ceil(OC/16)*16*C*T forward, ceil(C/16)*16*OC*T backward).
__kernel void nn_pack_weights(NN_ARRAY_IN(w),
                              const int C,
                              const int OC,
                              const int T,
                              const int oc_major,
                              const int backward,
                              const int flip,
                              NN_ARRAY_OUT(p),
                              const int count) {
  const int e = get_global_id(0);
  if (e >= count) return;
  const int l = e % CB;
  const int t = (e / CB) % T;
  const int rest = e / (CB * T);
  REAL v = (REAL)0;
  if (!backward) {
    const int c = rest % C;
    const int oc = (rest / C) * CB + l;
    if (oc < OC) v = w_gm[w_off + canonical_index(oc, c, t, C, OC, T, oc_major)];
  } else {
    const int oc = rest % OC;
    const int c = (rest / OC) * CB + l;
    const int ts = flip ? T - 1 - t : t;
    if (c < C) v = w_gm[w_off + canonical_index(oc, c, ts, C, OC, T, oc_major)];
  }
  p_gm[p_off + e] = v;
}

// dw (canonical) = sum over chunks (in order) of part[((chunk*ocbs + ocb)*Cp + c)*T + t][l];
// db[oc] = sum over chunks of bpart[(chunk*ocbs + ocb)*16 + l]. global: OC*C*T + OC.
__kernel void nn_reduce_weight_partials(NN_ARRAY_IN(part),
                                        const int bpart_off,
                                        const int chunks,
                                        const int C,
                                        const int Cp,
                                        const int OC,
                                        const int T,
                                        const int oc_major,
                                        NN_ARRAY_OUT(dw),
                                        NN_ARRAY_OUT(db)) {
  const int e = get_global_id(0);
  const int nw = OC * C * T;
  const int ocbs = nn_blocks(OC);
  if (e < nw) {
    int oc, c;
    const int t = e % T;
    if (oc_major) {
      c = (e / T) % C;
      oc = e / (T * C);
    } else {
      oc = (e / T) % OC;
      c = e / (T * OC);
    }
    __global const REAL* p = part_gm + part_off + ((oc / CB * Cp + c) * T + t) * CB + oc % CB;
    dw_gm[dw_off + e] = nn_add_strided((REAL)0, p, ocbs * Cp * T * CB, chunks);
  } else if (e < nw + OC) {
    const int oc = e - nw;
    db_gm[db_off + oc] = nn_add_strided((REAL)0, part_gm + bpart_off + oc, ocbs * CB, chunks);
  }
}
