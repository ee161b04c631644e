// SPDX-License-Identifier: MIT
// Pose metrics against hand-computed cases: zero error, a flipped translation is 180 degrees (no
// abs), a known rotation angle, scale invariance of t, failures count 180, accuracy and mAA.
#include "ness/eval/pose_metrics.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "ness/eval/eval_result.hpp"

#include "libness/src/eval/accuracy.hpp"
#include "tests/eval/pose/synthetic_scene.hpp"

namespace ness {
namespace {

TEST(PoseMetrics, IdentityHasZeroError) {
  EXPECT_NEAR(RotationErrorDeg(cv::Matx33d::eye(), cv::Matx33d::eye()), 0.0, 1e-9);
  EXPECT_NEAR(TranslationErrorDeg({1, 2, 3}, {1, 2, 3}), 0.0, 1e-5);
}

TEST(PoseMetrics, FlippedTranslationIs180Degrees) {
  EXPECT_NEAR(TranslationErrorDeg({0.3, -0.2, 0.9}, {-0.3, 0.2, -0.9}), 180.0, 1e-6);
  PoseEstimate est;
  est.success = true;
  est.pose.t = {1, 0, 0};
  RelativePose gt;
  gt.t = {-2, 0, 0};
  const PoseError e = ComputePoseError(est, gt);
  EXPECT_NEAR(e.translation_deg, 180.0, 1e-6);
  EXPECT_NEAR(e.rotation_deg, 0.0, 1e-9);
}

TEST(PoseMetrics, KnownAngles) {
  const cv::Matx33d R = test::RotationFromAxisAngle({0.2, 1, -0.3}, 30.0 * CV_PI / 180.0);
  EXPECT_NEAR(RotationErrorDeg(R, cv::Matx33d::eye()), 30.0, 1e-9);
  EXPECT_NEAR(RotationErrorDeg(cv::Matx33d::eye(), R), 30.0, 1e-9);
  EXPECT_NEAR(TranslationErrorDeg({1, 0, 0}, {0, 5, 0}), 90.0, 1e-9);
  EXPECT_NEAR(TranslationErrorDeg({1, 1, 0}, {3, 0, 0}), 45.0, 1e-9);
  // A rotation of 180 degrees.
  EXPECT_NEAR(
      RotationErrorDeg(cv::Matx33d(-1, 0, 0, 0, -1, 0, 0, 0, 1), cv::Matx33d::eye()), 180.0, 1e-6);
}

TEST(PoseMetrics, FailureCountsAs180) {
  PoseEstimate est;  // success = false
  const PoseError e = ComputePoseError(est, RelativePose{});
  EXPECT_EQ(e.rotation_deg, 180.0);
  EXPECT_EQ(e.translation_deg, 180.0);
}

TEST(PoseMetrics, AccuracyCurveIsInclusiveAndMaaIsTheMean) {
  const std::vector<double> errors = {0.5, 1.0, 1.5, 3.0, 10.0, 180.0, 10.01, 2.0};
  const std::vector<double> acc = AccuracyCurve(errors, PoseThresholdsDeg(10));
  ASSERT_EQ(acc.size(), 10u);
  const double n = 8;
  const double expected[10] = {
      2 / n, 4 / n, 5 / n, 5 / n, 5 / n, 5 / n, 5 / n, 5 / n, 5 / n, 6 / n};
  double mean = 0;
  for (int k = 0; k < 10; ++k) {
    EXPECT_DOUBLE_EQ(acc[k], expected[k]) << "threshold " << k + 1;
    mean += expected[k] / 10;
  }
  EXPECT_NEAR(MeanOf(acc), mean, 1e-12);
  EXPECT_EQ(AccuracyCurve({}, PoseThresholdsDeg(10)), std::vector<double>(10, 0.0));
  EXPECT_EQ(PoseThresholdsDeg(3), (std::vector<double>{1, 2, 3}));
}

}  // namespace
}  // namespace ness
