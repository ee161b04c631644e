// SPDX-License-Identifier: MIT
// Relative pose through the fundamental matrix (docs/evaluation.md section 5.2): OpenCV USAC
// (7-point, Sampson error, DEGENSAC-style degeneracy recovery), E = K1^T F K0, then
// cv::recoverPose on the RANSAC inliers in normalised coordinates (identity K, as the authors).
#include <opencv2/calib3d.hpp>

#include "ness/eval/pose.hpp"

#include "libness/src/eval/pose/pose_util.hpp"

namespace ness {
namespace {

int UsacFlag(UsacPreset preset) {
  switch (preset) {
    case UsacPreset::kDefault:
      return cv::USAC_DEFAULT;
    case UsacPreset::kAccurate:
      return cv::USAC_ACCURATE;
    case UsacPreset::kMagsac:
      return cv::USAC_MAGSAC;
  }
  return cv::USAC_DEFAULT;
}

}  // namespace

PoseEstimate EstimatePoseFundamental(const std::vector<cv::Point2d>& p0,
                                     const std::vector<cv::Point2d>& p1,
                                     const cv::Matx33d& K0,
                                     const cv::Matx33d& K1,
                                     const FundamentalOptions& options) {
  PoseEstimate est = pose_internal::StartEstimate(p0, p1, K0, K1, options);
  if (!est.failure.empty()) return est;
  try {
    cv::Mat mask;
    const cv::Mat F = cv::findFundamentalMat(p0,
                                             p1,
                                             UsacFlag(options.preset),
                                             options.threshold_px,
                                             options.confidence,
                                             options.max_iterations,
                                             mask);
    if (F.rows != 3 || F.cols != 3 || cv::norm(F) == 0 || mask.empty()) {
      est.failure = "no fundamental matrix found";
      return est;
    }
    std::vector<cv::Point2d> n0, n1;
    const cv::Matx33d K0_inv = K0.inv(), K1_inv = K1.inv();
    for (size_t i = 0; i < p0.size(); ++i) {
      if (!mask.at<uchar>(static_cast<int>(i))) continue;
      n0.push_back(pose_internal::Normalize(K0_inv, p0[i]));
      n1.push_back(pose_internal::Normalize(K1_inv, p1[i]));
    }
    est.num_inliers = static_cast<int>(n0.size());
    if (est.num_inliers < options.min_inliers) {
      est.failure = pose_internal::TooFew("inliers", est.num_inliers, options.min_inliers);
      return est;
    }
    cv::Matx33d F33;
    F.convertTo(F33, CV_64F);
    const cv::Matx33d E = K1.t() * F33 * K0;
    cv::Mat R, t;
    cv::recoverPose(cv::Mat(E), n0, n1, cv::Mat::eye(3, 3, CV_64F), R, t);
    return pose_internal::Finish(std::move(est), R, t);
  } catch (const cv::Exception& e) {
    est.failure = std::string("estimator threw: ") + e.what();
    return est;
  }
}

}  // namespace ness
