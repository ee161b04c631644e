// SPDX-License-Identifier: MIT
// Hand-computed cases for the HPatches metrics: exact correspondences under a known homography
// (MMA 1, repeatability 1, corner error 0), partial cases with known fractions, visibility,
// failures (+inf), accuracy curves and mAA, and the localisation error of points displaced by
// known offsets.
#include "ness/eval/homography_metrics.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "ness/eval/eval_result.hpp"

#include "libness/src/eval/accuracy.hpp"
#include "tests/test_util.hpp"

namespace ness {
namespace {

const cv::Matx33d kH(0.9, 0.1, 12.0, -0.05, 1.1, -7.0, 1e-4, -2e-4, 1.0);

std::vector<cv::Point2f> Grid(int w, int h, int step) {
  std::vector<cv::Point2f> p;
  for (int y = step; y < h - step; y += step)
    for (int x = step; x < w - step; x += step) p.emplace_back(x, y);
  return p;
}

TEST(HomographyMetrics, ExactCorrespondencesGiveMmaOneAndZeroCornerError) {
  const int w = 320, h = 240;
  const auto p1 = Grid(w, h, 20);
  std::vector<cv::Point2f> p2;
  std::vector<Match> matches;
  for (size_t i = 0; i < p1.size(); ++i) {
    const cv::Point2d q = WarpPoint(kH, p1[i]);
    p2.emplace_back(static_cast<float>(q.x), static_cast<float>(q.y));
    matches.push_back({static_cast<int>(i), static_cast<int>(i), 0.f});
  }
  const auto ct = ClassicalThresholds();
  for (double v : MatchingAccuracy(p1, p2, matches, kH, w, h, ct)) EXPECT_DOUBLE_EQ(v, 1.0);
  for (double v : Repeatability(p1, p2, kH, w, h, ct)) EXPECT_DOUBLE_EQ(v, 1.0);
  HomographyRansacOptions ro;
  ro.threshold = 1.0;
  const HomographyEstimate est = EstimateHomography(p1, p2, matches, ro);
  ASSERT_TRUE(est.ok) << est.failure;
  EXPECT_EQ(est.num_inliers, static_cast<int>(p1.size()));
  EXPECT_LT(CornerError(kH, est, w, h), 1e-3);
  HomographyEstimate exact;
  exact.ok = true;
  exact.h = kH;
  EXPECT_DOUBLE_EQ(CornerError(kH, exact, w, h), 0.0);
}

TEST(HomographyMetrics, KnownFractions) {
  // Identity H, 100x100 images. Image 1: 4 points; image 2 points offset by 0.5, 1.5, 2.5, 20 px.
  const cv::Matx33d id = cv::Matx33d::eye();
  std::vector<cv::Point2f> p1 = {{10, 10}, {30, 30}, {50, 50}, {70, 70}};
  std::vector<cv::Point2f> p2 = {{10.5, 10}, {31.5, 30}, {50, 52.5}, {90, 70}};
  std::vector<Match> m = {{0, 0, 0}, {1, 1, 0}, {2, 2, 0}, {3, 3, 0}};
  const std::vector<double> t = {1, 2, 3, 25};
  const auto mma = MatchingAccuracy(p1, p2, m, id, 100, 100, t);
  EXPECT_DOUBLE_EQ(mma[0], 0.25);
  EXPECT_DOUBLE_EQ(mma[1], 0.5);
  EXPECT_DOUBLE_EQ(mma[2], 0.75);
  EXPECT_DOUBLE_EQ(mma[3], 1.0);
  // Repeatability uses the nearest image-2 point, not the match: the same here.
  EXPECT_EQ(Repeatability(p1, p2, id, 100, 100, t), mma);
  // A wrong match (0 -> 3) changes MMA but not repeatability.
  m[0].index2 = 3;
  EXPECT_DOUBLE_EQ(MatchingAccuracy(p1, p2, m, id, 100, 100, t)[3], 0.75);
  // Points warping outside image 2 are excluded from both denominators.
  std::vector<cv::Point2f> q1 = {{10, 10}, {150, 10}};
  std::vector<cv::Point2f> q2 = {{10, 10}};
  std::vector<Match> qm = {{0, 0, 0}, {1, 0, 0}};
  EXPECT_DOUBLE_EQ(MatchingAccuracy(q1, q2, qm, id, 100, 100, {1})[0], 1.0);
  EXPECT_DOUBLE_EQ(Repeatability(q1, q2, id, 100, 100, {1})[0], 1.0);
  // Nothing visible / nothing in image 2: 0, not NaN.
  EXPECT_DOUBLE_EQ(Repeatability({{150, 10}}, q2, id, 100, 100, {1})[0], 0.0);
  EXPECT_DOUBLE_EQ(Repeatability(q1, {}, id, 100, 100, {1})[0], 0.0);
  EXPECT_DOUBLE_EQ(MatchingAccuracy(q1, q2, {}, id, 100, 100, {1})[0], 0.0);
}

// Image-2 points are the true warps of image-1 grid points under kH moved by known offsets:
// group A by (0.3, -0.4) (0.5 px), group B by (-0.6, 0.8) (1.0 px), group C by (-1.5, 2.0)
// (2.5 px), group D by (3.0, 2.0) (3.6 px: beyond 3 px, excluded). Points of image 1 warping
// outside image 2 have an image-2 point 0.1 px from their warp but are not visible: excluded.
TEST(HomographyMetrics, LocalizationErrorOfKnownOffsets) {
  const int w = 320, h = 240, w2 = 260, h2 = 200;  // image 2 smaller: some warps leave it
  const cv::Point2d offsets[4] = {{0.3, -0.4}, {-0.6, 0.8}, {-1.5, 2.0}, {3.0, 2.0}};
  const double distances[4] = {0.5, 1.0, 2.5, std::sqrt(13.0)};
  std::vector<cv::Point2f> p1, p2;
  int count[4] = {0, 0, 0, 0};
  int visible = 0;
  const auto grid = Grid(w, h, 20);
  for (size_t i = 0; i < grid.size(); ++i) {
    const cv::Point2f p = grid[i];
    const cv::Point2d q = WarpPoint(kH, p);
    p1.push_back(p);
    if (!IsVisible(q, w2, h2)) {
      p2.emplace_back(static_cast<float>(q.x + 0.1), static_cast<float>(q.y));
      continue;
    }
    ++visible;
    const int g = static_cast<int>(i % 4);
    ++count[g];
    p2.emplace_back(static_cast<float>(q.x + offsets[g].x), static_cast<float>(q.y + offsets[g].y));
  }
  // An image-1 point warping far outside image 2, and an image-2 point far from every warp,
  // change nothing.
  p1.push_back({-200, -200});
  p2.push_back({5, 5});
  ASSERT_GT(count[3], 10);
  ASSERT_LT(visible, static_cast<int>(p1.size()) - 1);  // some grid points leave image 2
  const LocalizationError le = MeasureLocalizationError(p1, p2, kH, w2, h2);
  EXPECT_EQ(le.num_visible, visible);
  EXPECT_EQ(le.num_correct, count[0] + count[1] + count[2]);
  const double want =
      (count[0] * distances[0] + count[1] * distances[1] + count[2] * distances[2]) /
      (count[0] + count[1] + count[2]);
  EXPECT_NEAR(le.mean_px, want, 1e-4);
  // A tighter threshold keeps group A alone; 4 px takes every visible point.
  const LocalizationError tight = MeasureLocalizationError(p1, p2, kH, w2, h2, 0.75);
  EXPECT_EQ(tight.num_correct, count[0]);
  EXPECT_NEAR(tight.mean_px, 0.5, 1e-4);
  const LocalizationError loose = MeasureLocalizationError(p1, p2, kH, w2, h2, 4.0);
  EXPECT_EQ(loose.num_correct, visible);
  double all = 0;
  for (int g = 0; g < 4; ++g) all += count[g] * distances[g];
  EXPECT_NEAR(loose.mean_px, all / visible, 1e-4);
}

TEST(HomographyMetrics, LocalizationErrorThresholdIsInclusiveAndEmptyIsNaN) {
  const cv::Matx33d id = cv::Matx33d::eye();
  // Exactly 3 px (integers, identity): correct. 3.01 px: not.
  const LocalizationError a = MeasureLocalizationError({{10, 10}}, {{13, 10}}, id, 100, 100);
  EXPECT_EQ(a.num_correct, 1);
  EXPECT_DOUBLE_EQ(a.mean_px, 3.0);
  const LocalizationError b = MeasureLocalizationError({{10, 10}}, {{13.01f, 10}}, id, 100, 100);
  EXPECT_EQ(b.num_visible, 1);
  EXPECT_EQ(b.num_correct, 0);
  EXPECT_TRUE(std::isnan(b.mean_px));
  // No image-2 points, or nothing visible: no correct point, NaN.
  EXPECT_TRUE(std::isnan(MeasureLocalizationError({{10, 10}}, {}, id, 100, 100).mean_px));
  const LocalizationError c = MeasureLocalizationError({{150, 10}}, {{150, 10}}, id, 100, 100);
  EXPECT_EQ(c.num_visible, 0);
  EXPECT_TRUE(std::isnan(c.mean_px));
}

TEST(HomographyMetrics, VisibilityIsInclusive) {
  EXPECT_TRUE(IsVisible({0, 0}, 10, 5));
  EXPECT_TRUE(IsVisible({9, 4}, 10, 5));
  EXPECT_FALSE(IsVisible({9.01, 4}, 10, 5));
  EXPECT_FALSE(IsVisible({-0.01, 2}, 10, 5));
}

TEST(HomographyMetrics, CornerErrorOfATranslation) {
  HomographyEstimate est;
  est.ok = true;
  est.h = cv::Matx33d(1, 0, 3, 0, 1, 4, 0, 0, 1);  // every corner off by (3, 4): 5 px
  EXPECT_NEAR(CornerError(cv::Matx33d::eye(), est, 640, 480), 5.0, 1e-12);
  est.ok = false;
  EXPECT_TRUE(std::isinf(CornerError(cv::Matx33d::eye(), est, 640, 480)));
}

TEST(HomographyMetrics, TooFewMatchesIsAFailure) {
  std::vector<cv::Point2f> p = {{0, 0}, {1, 0}, {0, 1}};
  std::vector<Match> m = {{0, 0, 0}, {1, 1, 0}, {2, 2, 0}};
  const auto est = EstimateHomography(p, p, m, HomographyRansacOptions{});
  EXPECT_FALSE(est.ok);
  EXPECT_NE(est.failure.find("3 matches"), std::string::npos);
  // Degenerate (collinear) points: no exception escapes, the pair fails.
  std::vector<cv::Point2f> c = {{0, 0}, {1, 1}, {2, 2}, {3, 3}, {4, 4}};
  std::vector<Match> cm;
  for (int i = 0; i < 5; ++i) cm.push_back({i, i, 0});
  EXPECT_NO_THROW(EstimateHomography(c, c, cm, HomographyRansacOptions{}));
}

TEST(HomographyMetrics, AccuracyCurveAndMaa) {
  const std::vector<double> errors = {0.5, 1.0, 2.5, 4.9, std::numeric_limits<double>::infinity()};
  const auto acc = AccuracyCurve(errors, HomographyThresholds());
  const std::vector<double> want = {0.4, 0.4, 0.6, 0.6, 0.8};  // inclusive <=
  ASSERT_EQ(acc.size(), want.size());
  for (size_t i = 0; i < want.size(); ++i) EXPECT_NEAR(acc[i], want[i], 1e-12);
  EXPECT_NEAR(MeanOf(acc), 0.56, 1e-12);
  EXPECT_EQ(AccuracyCurve({}, {1, 2}), std::vector<double>({0, 0}));
}

TEST(HomographyMetrics, RansacOptionsCheck) {
  HomographyRansacOptions o;
  std::string e;
  EXPECT_TRUE(o.Check(&e));
  o.threshold = 0;
  test::ExpectCheckFails(o, "threshold");
  o = {};
  o.confidence = 1;
  EXPECT_FALSE(o.Check(&e));
}

}  // namespace
}  // namespace ness
