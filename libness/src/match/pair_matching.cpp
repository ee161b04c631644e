// SPDX-License-Identifier: MIT
// MatchPair and VerifyMatches (pair_matching.hpp): ness::MatchDescriptors on one thread, then
// cv::findHomography / cv::findFundamentalMat with USAC_DEFAULT (a fixed seed, so the result is
// reproducible) keeping the inliers.
#include "libness/src/match/pair_matching.hpp"

#include <cmath>
#include <opencv2/calib3d.hpp>

namespace ness::match_internal {

namespace {

float CosineSimilarity(const cv::Mat& a, const cv::Mat& b) {
  const double na = cv::norm(a), nb = cv::norm(b);
  if (na == 0 || nb == 0) return 0.0f;
  return static_cast<float>(a.dot(b) / (na * nb));
}

}  // namespace

int MinimalSample(GeometricVerification verification) {
  switch (verification) {
    case GeometricVerification::kHomography:
      return 4;
    case GeometricVerification::kFundamental:
      return 8;
    case GeometricVerification::kNone:
      return 0;
  }
  return 0;
}

std::vector<int> VerifyMatches(const std::vector<cv::Point2f>& points0,
                               const std::vector<cv::Point2f>& points1,
                               const MatchFeaturesOptions& options,
                               cv::Mat* model_out) {
  if (model_out) model_out->release();
  const int n = static_cast<int>(points0.size());
  std::vector<int> kept;
  if (options.verify == GeometricVerification::kNone) {
    for (int i = 0; i < n; ++i) kept.push_back(i);
    return kept;
  }
  if (n < MinimalSample(options.verify)) return kept;
  cv::Mat mask, model;
  try {
    if (options.verify == GeometricVerification::kHomography) {
      model = cv::findHomography(points0,
                                 points1,
                                 cv::USAC_DEFAULT,
                                 options.ransac_threshold_px,
                                 mask,
                                 options.ransac_max_iterations,
                                 options.ransac_confidence);
    } else {
      model = cv::findFundamentalMat(points0,
                                     points1,
                                     cv::USAC_DEFAULT,
                                     options.ransac_threshold_px,
                                     options.ransac_confidence,
                                     options.ransac_max_iterations,
                                     mask);
    }
  } catch (const cv::Exception&) {
    return kept;  // a degenerate configuration: no model, no verified match
  }
  if (model.empty() || mask.empty() || static_cast<int>(mask.total()) != n) return kept;
  if (model_out && model.rows == 3 && model.cols == 3) model.convertTo(*model_out, CV_64F);
  for (int i = 0; i < n; ++i) {
    if (mask.at<uchar>(i)) kept.push_back(i);
  }
  return kept;
}

PairResult MatchPair(const io::StoredFeatures& f0,
                     const io::StoredFeatures& f1,
                     const MatchFeaturesOptions& options) {
  const int n0 = f0.keypoints.rows;
  PairResult r;
  r.matches0.assign(n0, -1);
  r.scores0.assign(n0, 0.0f);
  MatchOptions match = options.match;
  match.num_threads = 1;  // the pairs run in parallel
  const std::vector<Match> matches = MatchDescriptors(f0.descriptors, f1.descriptors, match);
  std::vector<cv::Point2f> p0, p1;
  for (const Match& m : matches) {
    r.candidates.emplace_back(m.index1, m.index2);
    p0.emplace_back(f0.keypoints.at<float>(m.index1, 0), f0.keypoints.at<float>(m.index1, 1));
    p1.emplace_back(f1.keypoints.at<float>(m.index2, 0), f1.keypoints.at<float>(m.index2, 1));
  }
  for (int k : VerifyMatches(p0, p1, options, &r.model)) {
    const Match& m = matches[k];
    r.matches0[m.index1] = m.index2;
    r.scores0[m.index1] =
        CosineSimilarity(f0.descriptors.row(m.index1), f1.descriptors.row(m.index2));
    ++r.num_matches;
  }
  return r;
}

}  // namespace ness::match_internal
