// SPDX-License-Identifier: MIT
// The public StabilityScorer API: options checks, fresh homographies per call, explicit
// homographies vs the reference, batches, AnnotateStability, grey conversion.
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include "ness/error.hpp"
#include "ness/stability.hpp"

#include "tests/reference/stability_reference.hpp"
#include "tests/test_util.hpp"

namespace ness {
namespace {

cv::Mat Checker(int rows, int cols) {
  cv::Mat m(rows, cols, CV_32FC1);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) m.at<float>(r, c) = ((r / 8 + c / 8) % 2) ? 0.8f : 0.2f;
  return m;
}

// Blurred uniform noise: no flat areas, so no exact or float ties between Shi-Tomasi scores.
cv::Mat Texture(int rows, int cols) {
  std::mt19937 rng(test::TestSeed());
  return test::BlurredUniformNoise(rows, cols, 1.f, 1.3, rng);
}

TEST(StabilityScorer, RejectsInvalidOptions) {
  StabilityOptions o;
  o.num_homographies = 0;
  EXPECT_THROW(StabilityScorer::Create(o), InvalidArgument);
}

TEST(StabilityScorer, SampledHomographiesAreFreshAndSeeded) {
  StabilityOptions o;
  o.num_homographies = 12;
  o.seed = 5;
  auto a = StabilityScorer::Create(o);
  auto b = StabilityScorer::Create(o);
  const cv::Mat img = Texture(40, 40);
  const std::vector<cv::Point> pts = {{8, 8}, {16, 8}, {20, 20}, {3, 30}, {0, 39}};
  const auto ra = a->Compute(img, pts);
  const auto first = a->last_homographies();
  const auto rb = b->Compute(img, pts);
  ASSERT_EQ(first.size(), 12u);
  EXPECT_EQ(ra.lambda, rb.lambda);  // same seed, same device: identical
  EXPECT_EQ(ra.repeatability, rb.repeatability);
  a->Compute(img, pts);
  EXPECT_NE(a->last_homographies()[0].val[0], first[0].val[0]);  // re-drawn per call
  // The explicit-homography path on the same set reproduces the first call.
  const auto again = a->Compute(img, pts, first);
  EXPECT_EQ(again.lambda, ra.lambda);
  const auto ref = reference::StabilityReference(img, pts, first, 5, 2, 19, 0.5);
  for (size_t k = 0; k < pts.size(); ++k) {
    EXPECT_NEAR(ra.lambda[k], ref.lambda[k], 1e-4 * ref.lambda[k] + 1e-6) << k;
    EXPECT_NEAR(ra.repeatability[k], ref.repeatability[k], 1e-6) << k;
  }
  EXPECT_FALSE(a->TimingReport().empty());
}

TEST(StabilityScorer, BatchSharesOneHomographySet) {
  StabilityOptions o;
  o.num_homographies = 10;
  auto s = StabilityScorer::Create(o);
  const cv::Mat a = Checker(33, 47), b = Checker(50, 21);
  const std::vector<cv::Point> pa = {{8, 8}, {16, 16}}, pb = {{7, 9}, {20, 49}, {0, 0}};
  const auto both = s->ComputeBatch({a, b}, {pa, pb});
  const auto homs = s->last_homographies();
  ASSERT_EQ(both.size(), 2u);
  ASSERT_EQ(both[1].lambda.size(), 3u);
  EXPECT_EQ(s->Compute(a, pa, homs).lambda, both[0].lambda);
  EXPECT_EQ(s->Compute(b, pb, homs).lambda, both[1].lambda);
  EXPECT_THROW(s->ComputeBatch({a}, {pa, pb}), InvalidArgument);
  EXPECT_THROW(s->Compute(cv::Mat(5, 5, CV_8UC1), pa), InvalidArgument);
  EXPECT_THROW(s->Compute(a, {{47, 0}}), InvalidArgument);
}

TEST(StabilityScorer, AnnotateFillsStabilityAtIntegerPixels) {
  StabilityOptions o;
  o.num_homographies = 8;
  auto s = StabilityScorer::Create(o);
  cv::Mat bgr(30, 30, CV_8UC3, cv::Scalar(40, 80, 120));
  cv::rectangle(bgr, cv::Rect(10, 10, 10, 10), cv::Scalar(250, 200, 220), cv::FILLED);
  std::vector<Keypoint> kps(3);
  kps[0].x = 10.2f, kps[0].y = 10.9f;
  kps[1].x = 15.5f, kps[1].y = 3.5f;
  kps[2].x = 29.99f, kps[2].y = 0.0f;
  const auto rs = AnnotateStability(*s, bgr, &kps);
  ASSERT_EQ(rs.size(), 3u);
  const cv::Mat gray = ToGrayFloat(bgr);
  const auto direct = s->Compute(gray, {{10, 10}, {15, 3}, {29, 0}}, s->last_homographies());
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(kps[i].stability, direct.lambda[i]) << i;
    EXPECT_EQ(rs[i], direct.repeatability[i]) << i;
  }
  EXPECT_THROW(AnnotateStability(*s, bgr, nullptr), InvalidArgument);
}

TEST(ToGrayFloat, UsesSpecWeightsAndScales) {
  cv::Mat bgr(1, 1, CV_8UC3, cv::Scalar(255, 0, 0));  // pure blue
  EXPECT_NEAR(ToGrayFloat(bgr).at<float>(0, 0), 0.114f, 1e-6);
  cv::Mat rgba(1, 1, CV_16UC4, cv::Scalar(0, 0, 65535, 65535));  // pure red (BGRA order)
  EXPECT_NEAR(ToGrayFloat(rgba).at<float>(0, 0), 0.299f, 1e-6);
  cv::Mat g(2, 2, CV_32FC1, cv::Scalar(0.25f));
  EXPECT_EQ(ToGrayFloat(g).at<float>(1, 1), 0.25f);
  EXPECT_THROW(ToGrayFloat(cv::Mat()), InvalidArgument);
  EXPECT_THROW(ToGrayFloat(cv::Mat(2, 2, CV_8UC2)), InvalidArgument);
  EXPECT_THROW(ToGrayFloat(cv::Mat(2, 2, CV_64FC1)), InvalidArgument);
  Keypoint k;
  k.x = -3, k.y = 100;
  EXPECT_EQ(KeypointPixel(k, 10, 20), cv::Point(0, 19));
}

}  // namespace
}  // namespace ness
