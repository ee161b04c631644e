// SPDX-License-Identifier: MIT
// HPatches metrics (ness/eval/homography_metrics.hpp): repeatability, localisation error, MMA,
// RANSAC homography and the mean corner error of the HPatches protocol.
#include "ness/eval/homography_metrics.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <sstream>

namespace ness {
namespace {

std::vector<double> Range(int n) {
  std::vector<double> t;
  for (int i = 1; i <= n; ++i) t.push_back(i);
  return t;
}

// For every image-1 point whose warp is visible in image 2, the distance from its warp to the
// nearest image-2 point (+inf when image 2 has none).
std::vector<double> NearestDistances(const std::vector<cv::Point2f>& points1,
                                     const std::vector<cv::Point2f>& points2,
                                     const cv::Matx33d& h,
                                     int width2,
                                     int height2) {
  std::vector<double> nearest;
  for (const auto& p : points1) {
    const cv::Point2d w = WarpPoint(h, p);
    if (!IsVisible(w, width2, height2)) continue;
    double best = std::numeric_limits<double>::infinity();
    for (const auto& q : points2) {
      const double dx = w.x - q.x, dy = w.y - q.y;
      best = std::min(best, dx * dx + dy * dy);
    }
    nearest.push_back(std::sqrt(best));
  }
  return nearest;
}

// For each threshold, the fraction of `values` at or below it (all 0 when there are none).
std::vector<double> FractionsWithin(const std::vector<double>& values,
                                    const std::vector<double>& thresholds) {
  std::vector<double> out(thresholds.size(), 0.0);
  if (values.empty()) return out;
  for (size_t t = 0; t < thresholds.size(); ++t) {
    size_t n = 0;
    for (double v : values) n += v <= thresholds[t] ? 1 : 0;
    out[t] = static_cast<double>(n) / values.size();
  }
  return out;
}

}  // namespace

std::vector<double> ClassicalThresholds() { return Range(10); }
std::vector<double> HomographyThresholds() { return Range(5); }

cv::Point2d WarpPoint(const cv::Matx33d& h, const cv::Point2d& p) {
  const cv::Vec3d q = h * cv::Vec3d(p.x, p.y, 1.0);
  const double z = std::max(q[2], 1e-8);
  return {q[0] / z, q[1] / z};
}

bool IsVisible(const cv::Point2d& p, int width, int height) {
  return p.x >= 0 && p.x <= width - 1 && p.y >= 0 && p.y <= height - 1;
}

std::vector<double> Repeatability(const std::vector<cv::Point2f>& points1,
                                  const std::vector<cv::Point2f>& points2,
                                  const cv::Matx33d& h,
                                  int width2,
                                  int height2,
                                  const std::vector<double>& thresholds) {
  return FractionsWithin(NearestDistances(points1, points2, h, width2, height2), thresholds);
}

LocalizationError MeasureLocalizationError(const std::vector<cv::Point2f>& points1,
                                           const std::vector<cv::Point2f>& points2,
                                           const cv::Matx33d& h,
                                           int width2,
                                           int height2,
                                           double threshold) {
  LocalizationError le;
  const std::vector<double> nearest = NearestDistances(points1, points2, h, width2, height2);
  le.num_visible = static_cast<int>(nearest.size());
  double sum = 0;
  for (double d : nearest) {
    if (!(d <= threshold)) continue;
    sum += d;
    ++le.num_correct;
  }
  le.mean_px = le.num_correct > 0 ? sum / le.num_correct : std::nan("");
  return le;
}

std::vector<double> MatchingAccuracy(const std::vector<cv::Point2f>& points1,
                                     const std::vector<cv::Point2f>& points2,
                                     const std::vector<Match>& matches,
                                     const cv::Matx33d& h,
                                     int width2,
                                     int height2,
                                     const std::vector<double>& thresholds) {
  std::vector<double> err;
  for (const auto& m : matches) {
    const cv::Point2d w = WarpPoint(h, points1.at(m.index1));
    if (!IsVisible(w, width2, height2)) continue;
    const cv::Point2f& q = points2.at(m.index2);
    err.push_back(std::hypot(w.x - q.x, w.y - q.y));
  }
  return FractionsWithin(err, thresholds);
}

bool HomographyRansacOptions::Check(std::string* error) const {
  std::ostringstream msg;
  if (!(threshold > 0) || !std::isfinite(threshold)) {
    msg << "Invalid HomographyRansacOptions::threshold = " << threshold
        << ". Violated constraint: threshold > 0";
  } else if (max_iterations < 1) {
    msg << "Invalid HomographyRansacOptions::max_iterations = " << max_iterations
        << ". Violated constraint: max_iterations >= 1";
  } else if (!(confidence > 0 && confidence < 1)) {
    msg << "Invalid HomographyRansacOptions::confidence = " << confidence
        << ". Violated constraint: 0 < confidence < 1";
  } else if (min_matches < 4 || min_inliers < 4) {
    msg << "Invalid HomographyRansacOptions::min_matches/min_inliers = " << min_matches << "/"
        << min_inliers << ". Violated constraint: both >= 4";
  }
  if (msg.str().empty()) return true;
  if (error) *error = msg.str();
  return false;
}

HomographyEstimate EstimateHomography(const std::vector<cv::Point2f>& points1,
                                      const std::vector<cv::Point2f>& points2,
                                      const std::vector<Match>& matches,
                                      const HomographyRansacOptions& options) {
  HomographyEstimate est;
  est.num_matches = static_cast<int>(matches.size());
  if (est.num_matches < options.min_matches) {
    est.failure =
        std::to_string(est.num_matches) + " matches < " + std::to_string(options.min_matches);
    return est;
  }
  std::vector<cv::Point2f> a, b;
  for (const auto& m : matches) {
    a.push_back(points1.at(m.index1));
    b.push_back(points2.at(m.index2));
  }
  cv::Mat mask, h;
  try {
    // OpenCV 4.6's classic RANSAC seeds its own local RNG: reproducible in any thread.
    h = cv::findHomography(
        a, b, cv::RANSAC, options.threshold, mask, options.max_iterations, options.confidence);
  } catch (const cv::Exception& e) {
    est.failure = std::string("cv::findHomography threw: ") + e.what();
    return est;
  }
  if (h.empty()) {
    est.failure = "cv::findHomography found no model";
    return est;
  }
  est.num_inliers = cv::countNonZero(mask);
  if (est.num_inliers < options.min_inliers) {
    est.failure =
        std::to_string(est.num_inliers) + " inliers < " + std::to_string(options.min_inliers);
    return est;
  }
  h.convertTo(h, CV_64F);
  est.h = cv::Matx33d(h.ptr<double>());
  est.ok = true;
  return est;
}

double CornerError(const cv::Matx33d& h_gt,
                   const HomographyEstimate& estimate,
                   int width1,
                   int height1) {
  if (!estimate.ok) return std::numeric_limits<double>::infinity();
  const cv::Point2d corners[4] = {
      {0, 0}, {width1 - 1.0, 0}, {width1 - 1.0, height1 - 1.0}, {0, height1 - 1.0}};
  double sum = 0;
  for (const auto& c : corners) {
    const cv::Point2d g = WarpPoint(h_gt, c), e = WarpPoint(estimate.h, c);
    sum += std::hypot(g.x - e.x, g.y - e.y);
  }
  const double err = sum / 4;
  return std::isfinite(err) ? err : std::numeric_limits<double>::infinity();
}

}  // namespace ness
