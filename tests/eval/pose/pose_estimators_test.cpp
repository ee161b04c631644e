// SPDX-License-Identifier: MIT
// The F (OpenCV USAC + recoverPose) and E (OpenGV) estimators recover a synthetic ground truth:
// under 0.1 degree with noise-free matches, a few tenths with noise and outliers; failures are
// reported, not thrown; bad arguments throw; repeated runs give the same pose.
#include <gtest/gtest.h>

#include "ness/error.hpp"
#include "ness/eval/pose.hpp"
#include "ness/eval/pose_metrics.hpp"

#include "tests/eval/pose/synthetic_scene.hpp"
#include "tests/test_util.hpp"

namespace ness {
namespace {

PoseEstimate Estimate(bool essential, const test::SyntheticScene& s, double threshold_px) {
  if (essential) {
    EssentialOptions o;
    o.threshold_px = threshold_px;
    return EstimatePoseEssential(s.p0, s.p1, s.K0, s.K1, o);
  }
  FundamentalOptions o;
  o.threshold_px = threshold_px;
  return EstimatePoseFundamental(s.p0, s.p1, s.K0, s.K1, o);
}

class PoseEstimators : public ::testing::TestWithParam<bool> {};

TEST_P(PoseEstimators, NoiseFreeMatchesRecoverGroundTruth) {
  std::mt19937 rng = test::TestRng();
  for (int trial = 0; trial < 5; ++trial) {
    test::SceneSpec spec;
    spec.num_points = 300;
    spec.rotation_deg = 5.0 + 5.0 * trial;
    const test::SyntheticScene s = test::MakeScene(spec, rng);
    const PoseEstimate est = Estimate(GetParam(), s, 0.6);
    ASSERT_TRUE(est.success) << est.failure;
    const PoseError e = ComputePoseError(est, s.gt);
    EXPECT_LT(e.rotation_deg, 0.1) << "trial " << trial;
    EXPECT_LT(e.translation_deg, 0.1) << "trial " << trial;
    EXPECT_GE(est.num_inliers, 290);
  }
}

TEST_P(PoseEstimators, NoisyMatchesWithOutliers) {
  std::mt19937 rng = test::TestRng();
  test::SceneSpec spec;
  spec.num_points = 600;
  spec.noise_px = 0.5;
  spec.outlier_fraction = 0.25;
  const test::SyntheticScene s = test::MakeScene(spec, rng);
  const PoseEstimate est = Estimate(GetParam(), s, GetParam() ? 2.0 : 1.0);
  ASSERT_TRUE(est.success) << est.failure;
  const PoseError e = ComputePoseError(est, s.gt);
  EXPECT_LT(e.rotation_deg, 0.5);
  EXPECT_LT(e.translation_deg, 2.0);
  EXPECT_GT(est.num_inliers, 350);
  EXPECT_LT(est.num_inliers, 500);  // the 150 outliers are not all inliers
}

TEST_P(PoseEstimators, RepeatedRunsAreIdentical) {
  std::mt19937 rng = test::TestRng();
  test::SceneSpec spec;
  spec.noise_px = 1.0;
  spec.outlier_fraction = 0.3;
  const test::SyntheticScene s = test::MakeScene(spec, rng);
  const PoseEstimate a = Estimate(GetParam(), s, 1.0), b = Estimate(GetParam(), s, 1.0);
  ASSERT_TRUE(a.success && b.success);
  EXPECT_EQ(a.num_inliers, b.num_inliers);
  for (int i = 0; i < 9; ++i) EXPECT_EQ(a.pose.R.val[i], b.pose.R.val[i]);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(a.pose.t[i], b.pose.t[i]);
}

TEST_P(PoseEstimators, TooFewMatchesIsAFailureNotAThrow) {
  std::mt19937 rng = test::TestRng();
  test::SceneSpec spec;
  spec.num_points = 7;
  const test::SyntheticScene s = test::MakeScene(spec, rng);
  const PoseEstimate est = Estimate(GetParam(), s, 1.0);
  EXPECT_FALSE(est.success);
  EXPECT_EQ(est.failure, "7 matches < 8");
  EXPECT_EQ(ComputePoseError(est, s.gt).rotation_deg, 180.0);
}

TEST_P(PoseEstimators, PureOutliersFailOrAreFarOff) {
  std::mt19937 rng = test::TestRng();
  test::SceneSpec spec;
  spec.num_points = 200;
  spec.outlier_fraction = 1.0;
  const test::SyntheticScene s = test::MakeScene(spec, rng);
  const PoseEstimate est = Estimate(GetParam(), s, 0.5);
  // Random correspondences admit no pose with many inliers.
  if (est.success) {
    EXPECT_LT(est.num_inliers, 100);
  }
}

TEST_P(PoseEstimators, DegenerateInputsDoNotThrow) {
  // All points identical: the estimators report a failure (or an arbitrary pose), never throw.
  std::vector<cv::Point2d> p(20, cv::Point2d(10, 10));
  const cv::Matx33d K(500, 0, 320, 0, 500, 240, 0, 0, 1);
  if (GetParam()) {
    EXPECT_NO_THROW(EstimatePoseEssential(p, p, K, K, EssentialOptions{}));
  } else {
    EXPECT_NO_THROW(EstimatePoseFundamental(p, p, K, K, FundamentalOptions{}));
  }
}

INSTANTIATE_TEST_SUITE_P(FundamentalAndEssential,
                         PoseEstimators,
                         ::testing::Values(false, true),
                         [](const auto& info) { return info.param ? "Essential" : "Fundamental"; });

TEST(PoseEstimatorArguments, BadArgumentsThrow) {
  const cv::Matx33d K(500, 0, 320, 0, 500, 240, 0, 0, 1);
  std::vector<cv::Point2d> a(10), b(9);
  EXPECT_THROW(EstimatePoseFundamental(a, b, K, K, {}), InvalidArgument);
  EXPECT_THROW(EstimatePoseEssential(a, b, K, K, {}), InvalidArgument);
  FundamentalOptions f;
  f.threshold_px = 0;
  std::string error;
  EXPECT_FALSE(f.Check(&error));
  EXPECT_NE(error.find("threshold_px"), std::string::npos);
  EXPECT_THROW(EstimatePoseFundamental(a, a, K, K, f), InvalidArgument);
  EssentialOptions e;
  e.confidence = 1.0;
  EXPECT_FALSE(e.Check(&error));
  EXPECT_THROW(EstimatePoseEssential(a, a, K, K, e), InvalidArgument);
  EXPECT_THROW(EstimatePoseEssential(a, a, cv::Matx33d::zeros(), K, {}), InvalidArgument);
  EXPECT_EQ(ParseUsacPreset("accurate"), UsacPreset::kAccurate);
  EXPECT_THROW(ParseUsacPreset("ransac"), InvalidArgument);
}

}  // namespace
}  // namespace ness
