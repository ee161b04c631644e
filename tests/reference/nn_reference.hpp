// SPDX-License-Identifier: MIT
// Naive double-precision references of the NeSS U-Net operations (docs/algorithm.md sections 6-7)
// on plain NCHW arrays ([n][c][y][x], row-major), written from the definitions, for the tests
// of kernels/nn. No blocking, no tiling: the loops follow the formulas.
#pragma once

#include <cstdint>
#include <vector>

namespace ness::reference {

using Vec = std::vector<double>;

// y[n][oc][y][x] = b[oc] + sum_c,ky,kx x[n][c][y+ky-1][x+kx-1] * w[oc][c][ky][kx] (zero pad).
Vec Conv3x3Forward(const Vec& x, const Vec& w, const Vec& b, int n, int c, int oc, int h, int wd);
Vec Conv3x3BackwardData(const Vec& dy, const Vec& w, int n, int c, int oc, int h, int wd);
// dw [oc][c][3][3] and db [oc].
void Conv3x3BackwardWeights(
    const Vec& x, const Vec& dy, int n, int c, int oc, int h, int wd, Vec* dw, Vec* db);

// y[n][oc][2i+a][2j+b] = b[oc] + sum_c x[n][c][i][j] * w[c][oc][a][b]; h, wd: input size.
Vec ConvT2x2Forward(const Vec& x, const Vec& w, const Vec& b, int n, int c, int oc, int h, int wd);
Vec ConvT2x2BackwardData(const Vec& dy, const Vec& w, int n, int c, int oc, int h, int wd);
void ConvT2x2BackwardWeights(
    const Vec& x, const Vec& dy, int n, int c, int oc, int h, int wd, Vec* dw, Vec* db);

// BatchNorm2d training forward (+ReLU): batch mean, biased variance; updates running stats
// (momentum, unbiased variance). mean/invstd out.
Vec BatchNormTrain(const Vec& x,
                   const Vec& gamma,
                   const Vec& beta,
                   int n,
                   int c,
                   int h,
                   int wd,
                   double momentum,
                   double eps,
                   bool relu,
                   Vec* running_mean,
                   Vec* running_var,
                   Vec* mean,
                   Vec* invstd);
Vec BatchNormInference(const Vec& x,
                       const Vec& gamma,
                       const Vec& beta,
                       const Vec& running_mean,
                       const Vec& running_var,
                       int n,
                       int c,
                       int h,
                       int wd,
                       double eps,
                       bool relu);
// Backward of BatchNormTrain (batch statistics recomputed from x). dy: gradient of the output.
Vec BatchNormBackward(const Vec& x,
                      const Vec& dy,
                      const Vec& gamma,
                      const Vec& beta,
                      int n,
                      int c,
                      int h,
                      int wd,
                      double eps,
                      bool relu,
                      Vec* dgamma,
                      Vec* dbeta);

// Max-pool 2x2/2 with floor; argmax in {0..3} = 2*dy + dx, first maximum on ties.
Vec MaxPoolForward(const Vec& x, int n, int c, int h, int wd, std::vector<int>* argmax);
Vec MaxPoolBackward(const Vec& dy, const std::vector<int>& argmax, int n, int c, int h, int wd);

// Bilinear sampling of map [n][1][h][w] at kp [n][k][{x,y}] (pixel centres at +0.5, zero
// outside) and its transpose.
Vec SampleBilinear(const Vec& map, const Vec& kp, int n, int k, int h, int wd);
Vec SampleBilinearTranspose(const Vec& dv, const Vec& kp, int n, int k, int h, int wd);

// Masked regression loss (docs/algorithm.md section 7); returns L, fills dv and per-image losses.
double MaskedLoss(
    const Vec& v, const Vec& t, const Vec& m, int n, int k, Vec* dv, Vec* per_image, int* counted);

// One PyTorch Adam step in double.
void AdamStep(Vec* p,
              const Vec& g,
              Vec* m,
              Vec* v,
              long long t,
              double lr,
              double b1,
              double b2,
              double eps,
              double wd);

}  // namespace ness::reference
