// SPDX-License-Identifier: MIT
// Naive double-precision references of the Shi-Tomasi family (docs/algorithm.md sections 1-4): grey
// conversion, the four score maps written directly from their 2-D definitions (no separable
// filters, no padding tricks), NMS with raster-order ties, exact top-k and the Newton step.
// Maps are row-major W x H vectors: m[y * W + x].
#pragma once

#include <opencv2/core.hpp>
#include <vector>

#include "ness/detector.hpp"

namespace ness::reference {

struct Map {
  int width = 0;
  int height = 0;
  std::vector<double> v;
  double at(int x, int y) const { return v[static_cast<size_t>(y) * width + x]; }
  // 0 outside the image (zero padding).
  double at0(int x, int y) const {
    return (x < 0 || y < 0 || x >= width || y >= height) ? 0.0 : at(x, y);
  }
};

// grey = 0.299 R + 0.587 G + 0.114 B of the [0, 1]-scaled pixel (BGR / BGRA order).
Map Grey(const cv::Mat& image);
// kind: kShiTomasi, kHarris, kDoH or kLoG, exactly as ness/detector.hpp defines them.
Map Score(const Map& grey, DetectorKind kind, double harris_k = 0.04);
Map FromMat(const cv::Mat& m);  // CV_32FC1 / CV_64FC1

struct RefCandidate {
  int x, y;
  double score;
};
// First maximum in raster order of the (2r+1)^2 window (outside = -inf), S > threshold,
// border <= x < W - border (same for y); in raster order.
std::vector<RefCandidate> Nms(const Map& score, int radius, int border, double threshold);
// Sorted by score descending, ties by raster order, truncated to k (k < 0: all).
std::vector<RefCandidate> TopK(std::vector<RefCandidate> candidates, int k);
// The Newton step at integer pixel (x, y) of `score` (0 outside): the raw offset -H^-1 g where H
// is negative definite (dxx < 0, det > 0), det > min_det and det > min_rel_det * S(x, y)^2
// (DetectorOptions' defaults: 0 and 1e-3); else (0, 0).
cv::Point2d SubpixelOffset(
    const Map& score, int x, int y, double min_det = 0.0, double min_rel_det = 1e-3);

// SubpixelMethod::kTensor by brute force: A, B, C at any (possibly fractional) position p are
// the windowed sums of docs/algorithm.md section 2 (products 0 outside the image) at the 6 x 6
// integer positions around p, each weighted by the product of 1-D Lanczos-3 weights normalised over
// their 6 taps; the score (min-eig, or det - k tr^2 when harris_k >= 0) is maximised over a 101 x
// 101 grid of step 0.01 covering [-0.5, 0.5]^2 around the integer pixel (x, y). Returns the offset.
cv::Point2d TensorSubpixelOffset(const Map& grey, int x, int y, double harris_k = -1.0);
// The interpolated score at (x + ox, y + oy) (|ox|, |oy| <= 0.5), as above.
double TensorScoreAt(const Map& grey, int x, int y, double ox, double oy, double harris_k = -1.0);
}  // namespace ness::reference
