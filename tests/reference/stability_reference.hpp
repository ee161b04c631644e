// SPDX-License-Identifier: MIT
// Naive double-precision reference of the whole stability computation (docs/algorithm.md section
// 5), written straight from the text: bilinear sampling of the image at H^-1-mapped grid points
// (zero padding), the second resampling, the full-patch Shi-Tomasi score with zero padding
// (docs/algorithm.md section 2 formulas), masked argmax, e = H^-1 l - c, Sigma, lambda, RS. No
// tables, no floats.
#pragma once

#include <opencv2/core.hpp>
#include <vector>

namespace ness::reference {

struct StabilityReferenceOutput {
  std::vector<double> lambda;          // [keypoint]
  std::vector<double> repeatability;   // [keypoint]
  std::vector<int> argmax;             // [keypoint][j], row-major index in the central window
  std::vector<double> central_scores;  // [keypoint][j][nms * nms] Shi-Tomasi scores
  std::vector<double> patches;         // [keypoint][j][p][p] the resampled patch P_j
};

// gray: CV_32FC1. pixels: integer keypoints (col, row). forced_argmax (optional, [keypoint][j]):
// use these argmax indices instead of the reference's own (to score a tie the other way).
StabilityReferenceOutput StabilityReference(const cv::Mat& gray,
                                            const std::vector<cv::Point>& pixels,
                                            const std::vector<cv::Matx33d>& homographies,
                                            int nms,
                                            int border,
                                            int ps,
                                            double repeat_epsilon,
                                            const std::vector<int>* forced_argmax = nullptr);

// Shi-Tomasi score (docs/algorithm.md section 2) of a rows x cols array with zero padding, in
// double.
std::vector<double> ShiTomasiReference(const std::vector<double>& image, int rows, int cols);

}  // namespace ness::reference
