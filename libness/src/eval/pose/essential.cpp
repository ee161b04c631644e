// SPDX-License-Identifier: MIT
// Relative pose through the essential matrix on bearing vectors (docs/evaluation.md section 7.2):
// OpenGV 5-point Stewenius RANSAC with threshold 1 - cos(theta) on the two-view score, the
// authors' per-view inlier test (angle < theta in each view), Levenberg-Marquardt refinement on
// those inliers, and conversion of OpenGV's T21 (p0 = R p1 + t) to x1 = R^T x0 - R^T t.
#include <algorithm>
#include <cmath>
#include <memory>
#include <opengv/relative_pose/CentralRelativeAdapter.hpp>
#include <opengv/relative_pose/methods.hpp>
#include <opengv/sac/Ransac.hpp>
#include <opengv/sac_problems/relative_pose/CentralRelativePoseSacProblem.hpp>
#include <opengv/triangulation/methods.hpp>

#include "ness/eval/pose.hpp"

#include "libness/src/eval/pose/pose_util.hpp"

namespace ness {
namespace {

using opengv::bearingVectors_t;
using opengv::relative_pose::CentralRelativeAdapter;
using Problem = opengv::sac_problems::relative_pose::CentralRelativePoseSacProblem;

opengv::bearingVector_t Bearing(const cv::Matx33d& K_inv, const cv::Point2d& p) {
  const cv::Vec3d v = K_inv * cv::Vec3d(p.x, p.y, 1.0);
  return opengv::bearingVector_t(v[0], v[1], v[2]).normalized();
}

double AngleBetween(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const double c = a.normalized().dot(b.normalized());
  return std::acos(std::clamp(c, -1.0, 1.0));
}

// Inliers of (R, t) in OpenGV convention (p0 = R p1 + t): the triangulated point must lie within
// theta of the bearing in each view separately.
std::vector<int> PerViewInliers(CentralRelativeAdapter& adapter,
                                const opengv::rotation_t& R,
                                const opengv::translation_t& t,
                                double theta) {
  adapter.setR12(R);
  adapter.sett12(t);
  std::vector<int> inliers;
  for (size_t i = 0; i < adapter.getNumberCorrespondences(); ++i) {
    const opengv::point_t X = opengv::triangulation::triangulate(adapter, i);
    const Eigen::Vector3d X1 = R.transpose() * (X - t);
    if (!X.allFinite() || !X1.allFinite()) continue;
    if (AngleBetween(X, adapter.getBearingVector1(i)) < theta &&
        AngleBetween(X1, adapter.getBearingVector2(i)) < theta) {
      inliers.push_back(static_cast<int>(i));
    }
  }
  return inliers;
}

}  // namespace

PoseEstimate EstimatePoseEssential(const std::vector<cv::Point2d>& p0,
                                   const std::vector<cv::Point2d>& p1,
                                   const cv::Matx33d& K0,
                                   const cv::Matx33d& K1,
                                   const EssentialOptions& options) {
  PoseEstimate est = pose_internal::StartEstimate(p0, p1, K0, K1, options);
  if (!est.failure.empty()) return est;
  try {
    const cv::Matx33d K0_inv = K0.inv(), K1_inv = K1.inv();
    bearingVectors_t b0, b1;
    b0.reserve(p0.size());
    b1.reserve(p1.size());
    for (size_t i = 0; i < p0.size(); ++i) {
      b0.push_back(Bearing(K0_inv, p0[i]));
      b1.push_back(Bearing(K1_inv, p1[i]));
    }
    const double px = options.threshold_px;
    const double theta = std::min({std::atan2(px, K0(0, 0)),
                                   std::atan2(px, K0(1, 1)),
                                   std::atan2(px, K1(0, 0)),
                                   std::atan2(px, K1(1, 1))});
    CentralRelativeAdapter adapter(b0, b1);
    // randomSeed = false: OpenGV seeds its generator with a fixed value, so runs repeat.
    auto problem = std::make_shared<Problem>(adapter, Problem::STEWENIUS, false);
    opengv::sac::Ransac<Problem> ransac;
    ransac.sac_model_ = problem;
    ransac.threshold_ = 1.0 - std::cos(theta);
    ransac.max_iterations_ = options.max_iterations;
    ransac.probability_ = options.confidence;
    if (!ransac.computeModel()) {
      est.failure = "OpenGV RANSAC found no model";
      return est;
    }
    opengv::rotation_t R = ransac.model_coefficients_.block<3, 3>(0, 0);
    opengv::translation_t t = ransac.model_coefficients_.col(3);
    std::vector<int> inliers = PerViewInliers(adapter, R, t, theta);
    est.num_inliers = static_cast<int>(inliers.size());
    if (est.num_inliers < options.min_inliers) {
      est.failure = pose_internal::TooFew("inliers", est.num_inliers, options.min_inliers);
      return est;
    }
    if (options.refine) {
      adapter.setR12(R);
      adapter.sett12(t);
      const opengv::transformation_t T =
          opengv::relative_pose::optimize_nonlinear(adapter, inliers);
      R = T.block<3, 3>(0, 0);
      t = T.col(3);
      est.num_inliers = static_cast<int>(PerViewInliers(adapter, R, t, theta).size());
    }
    // OpenGV: p0 = R p1 + t  =>  p1 = R^T p0 - R^T t.
    const Eigen::Matrix3d R01 = R.transpose();
    const Eigen::Vector3d t01 = -R.transpose() * t;
    cv::Mat R_cv(3, 3, CV_64F), t_cv(3, 1, CV_64F);
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) R_cv.at<double>(r, c) = R01(r, c);
      t_cv.at<double>(r) = t01(r);
    }
    return pose_internal::Finish(std::move(est), R_cv, t_cv);
  } catch (const std::exception& e) {
    est.failure = std::string("estimator threw: ") + e.what();
    return est;
  }
}

}  // namespace ness
