// SPDX-License-Identifier: MIT
// Device self-check: y[i] = a * x[i] + b for i < n, in float. Used by `ness selfcheck` and the
// README's main command to prove that the selected device compiles and runs ness kernels.
// x, y: [i], n elements.

__kernel void selfcheck_axpb(
    __global const float* x_gm, __global float* y_gm, const float a, const float b, const int n) {
  const int i = get_global_id(0);
  if (i < n) y_gm[i] = fma(a, x_gm[i], b);
}
