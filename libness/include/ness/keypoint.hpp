// SPDX-License-Identifier: MIT
// A detected keypoint. Coordinates are in the ORIGINAL input image, in the continuous frame where
// pixel (col i, row j) has its centre at (i + 0.5, j + 0.5) (docs/algorithm.md, "Coordinates"
// before section 1); add -0.5 to get OpenCV's integer-centre convention (ness::ToOpenCvPoint does
// it).
#pragma once

#include <limits>
#include <opencv2/core.hpp>
#include <vector>

namespace ness {

struct Keypoint {
  float x = 0;  // pixels, pixel-centre convention, after the sub-pixel step if enabled
  float y = 0;
  // The value the detector ranked by (larger is better): the base score for Shi-Tomasi / Harris /
  // DoH / LoG, exp(-lambda) for SS-ST, RS for RS-ST, exp(-NeSS) for NeSS-ST.
  float score = 0;
  // The base detector response S at the keypoint's integer pixel (Shi-Tomasi for SS-ST/NeSS-ST).
  float base_score = 0;
  // lambda, the stability score (smaller = more stable); NaN unless computed.
  float stability = std::numeric_limits<float>::quiet_NaN();
  // The NeSS regressor output at the keypoint; NaN unless a model ran.
  float ness = std::numeric_limits<float>::quiet_NaN();
};

// (x - 0.5, y - 0.5): OpenCV's convention, where pixel centres are integers.
inline cv::Point2f ToOpenCvPoint(const Keypoint& k) { return {k.x - 0.5f, k.y - 0.5f}; }

}  // namespace ness
