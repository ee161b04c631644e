// SPDX-License-Identifier: MIT
// HPatches metrics (docs/evaluation.md sections 3.2-3.6): warping, repeatability, MMA, RANSAC
// homography estimation and the mean corner error, plus SuperPoint's localisation error. All
// points are in OpenCV's convention (pixel centres at integer coordinates) and H maps image-1
// points to image-2 points in that convention.
#pragma once

#include <limits>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "ness/matching.hpp"

namespace ness {

// The classical thresholds 1, 2, ..., 10 px and the homography thresholds 1, ..., 5 px.
std::vector<double> ClassicalThresholds();
std::vector<double> HomographyThresholds();

// dehomog(H [x, y, 1]^T); the divisor is clamped at 1e-8 as the authors do.
cv::Point2d WarpPoint(const cv::Matx33d& h, const cv::Point2d& p);
// Inside the image-2 pixel-centre rectangle: 0 <= x <= width-1 and 0 <= y <= height-1.
bool IsVisible(const cv::Point2d& p, int width, int height);

// One-directional repeatability (docs/evaluation.md section 3.3): for every image-1 point whose
// warp is visible in image 2, d_i = distance to the nearest image-2 point; rep(tau) = #{d_i <= tau}
// / #visible (0 when nothing is visible, and when image 2 has no points).
std::vector<double> Repeatability(const std::vector<cv::Point2f>& points1,
                                  const std::vector<cv::Point2f>& points2,
                                  const cv::Matx33d& h,
                                  int width2,
                                  int height2,
                                  const std::vector<double>& thresholds);

// Localisation error as in the SuperPoint paper's HPatches table: every image-1 point whose
// warp is visible in image 2 takes the nearest image-2 point (no descriptors); it is correctly
// re-detected when that distance is <= threshold px, and the error is the mean distance over
// the correctly re-detected points.
struct LocalizationError {
  double mean_px = std::numeric_limits<double>::quiet_NaN();  // NaN: none correctly re-detected
  int num_visible = 0;  // image-1 points warping inside image 2
  int num_correct = 0;  // of those, re-detected within the threshold
};
LocalizationError MeasureLocalizationError(const std::vector<cv::Point2f>& points1,
                                           const std::vector<cv::Point2f>& points2,
                                           const cv::Matx33d& h,
                                           int width2,
                                           int height2,
                                           double threshold = 3.0);

// Mean matching accuracy (docs/evaluation.md section 3.4): among matches whose image-1 point warps
// inside image 2, the fraction with ||p2 - H p1|| <= tau (0 when there are none).
std::vector<double> MatchingAccuracy(const std::vector<cv::Point2f>& points1,
                                     const std::vector<cv::Point2f>& points2,
                                     const std::vector<Match>& matches,
                                     const cv::Matx33d& h,
                                     int width2,
                                     int height2,
                                     const std::vector<double>& thresholds);

struct HomographyRansacOptions {
  double threshold = 5.4;      // reprojection threshold, px (> 0); NeSS-ST tuned value
  int max_iterations = 10000;  // cv::findHomography maxIters
  double confidence = 0.9999;
  int min_matches = 4;  // fewer matches -> failure
  int min_inliers = 4;  // fewer RANSAC inliers -> failure
  bool Check(std::string* error) const;
};

struct HomographyEstimate {
  bool ok = false;
  cv::Matx33d h = cv::Matx33d::eye();
  int num_matches = 0;
  int num_inliers = 0;
  std::string failure;  // why, when !ok
};

// cv::findHomography(RANSAC, threshold, maxIters, confidence) on the matched points
// (docs/evaluation.md section 3.5). Never throws for degenerate data: an OpenCV exception becomes a
// failure with its message.
HomographyEstimate EstimateHomography(const std::vector<cv::Point2f>& points1,
                                      const std::vector<cv::Point2f>& points2,
                                      const std::vector<Match>& matches,
                                      const HomographyRansacOptions& options);

// Mean over the four image-1 corners (0,0), (W-1,0), (W-1,H-1), (0,H-1) of
// ||H_gt c - H_est c|| in px (docs/evaluation.md section 3.6; the authors' corners at pixel
// centres). +inf for a failed estimate (docs/evaluation.md section 3.6) or a non-finite warp.
double CornerError(const cv::Matx33d& h_gt,
                   const HomographyEstimate& estimate,
                   int width1,
                   int height1);

}  // namespace ness
