// SPDX-License-Identifier: MIT
// Sub-pixel refinement by the interpolated structure tensor (SubpixelMethod::kTensor): the
// keypoint moves to the maximum, over its own pixel, of the Shi-Tomasi (or Harris) score of the
// structure tensor A, B, C interpolated with a normalised Lanczos-3 kernel (internal to libness).
#pragma once

#include <opencv2/core.hpp>

namespace ness::internal {

// grey: CV_32FC1 in [0, 1] (the detector's grey image, 0 outside it). (x, y): the integer
// pixel of an NMS maximum (sample coordinates: pixel (i, j) at (i, j)). harris_k < 0 selects the
// smallest eigenvalue (Shi-Tomasi), otherwise det - harris_k tr^2. Returns the offset
// (dx, dy), each in [-0.5, 0.5], of the maximum of the interpolated score over the pixel
// (a 21 x 21 grid of step 0.05, then 11 x 11 of step 0.01 around the best; ties: first in
// raster order), so that the keypoint is (x + 0.5 + dx, y + 0.5 + dy).
cv::Point2f TensorSubpixelOffset(const cv::Mat& grey, int x, int y, float harris_k = -1.0f);

}  // namespace ness::internal
