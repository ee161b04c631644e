// SPDX-License-Identifier: MIT
// SS-ST and RS-ST through ness::Detector: candidates, selection order and tie-breaks, the
// stability field, and agreement with the Shi-Tomasi detector's candidates scored by the public
// StabilityScorer on the same homographies.
#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>
#include <opencv2/imgproc.hpp>

#include "ness/detector.hpp"
#include "ness/error.hpp"
#include "ness/stability.hpp"

#include "tests/test_util.hpp"

namespace ness {
namespace {

// Squares (corners), a bar (edges) and a noise patch on a grey background, CV_32FC1.
cv::Mat Scene(int rows, int cols) {
  cv::Mat img(rows, cols, CV_32FC1, cv::Scalar(0.3f));
  cv::rectangle(img, cv::Rect(10, 12, 15, 15), cv::Scalar(0.9f), cv::FILLED);
  cv::rectangle(img, cv::Rect(40, 30, 12, 9), cv::Scalar(0.05f), cv::FILLED);
  cv::rectangle(img, cv::Rect(5, 50, 60, 4), cv::Scalar(0.7f), cv::FILLED);
  std::mt19937 rng(test::TestSeed());
  std::uniform_real_distribution<float> u(0.f, 1.f);
  for (int r = 60; r < rows - 5; ++r)
    for (int c = 30; c < cols - 5; ++c) img.at<float>(r, c) = u(rng);
  return img;
}

DetectorOptions Options(DetectorKind kind, int k) {
  DetectorOptions o;
  o.kind = kind;
  o.num_keypoints = k;
  o.stability.num_homographies = 40;
  o.stability.seed = 11;
  return o;
}

TEST(StabilityDetector, CreateValidatesStabilityOptions) {
  auto o = Options(DetectorKind::kSsSt, 10);
  o.stability.num_homographies = 0;
  std::string error;
  EXPECT_FALSE(o.Check(&error));
  EXPECT_NE(error.find("stability"), std::string::npos) << error;
  EXPECT_THROW(Detector::Create(o), InvalidArgument);
  EXPECT_EQ(ParseDetectorKind("ss-st"), DetectorKind::kSsSt);
  EXPECT_EQ(ParseDetectorKind("rs-st"), DetectorKind::kRsSt);
}

// SS-ST = every Shi-Tomasi NMS candidate with S > t_Shi, scored by lambda, k smallest kept.
TEST(StabilityDetector, SsStMatchesScoredShiTomasiCandidates) {
  const cv::Mat img = Scene(96, 90);
  const int k = 25;
  auto o = Options(DetectorKind::kSsSt, k);
  o.subpixel = false;
  auto ss = Detector::Create(o);
  const Detection det = ss->Detect(img);

  DetectorOptions st = o;
  st.kind = DetectorKind::kShiTomasi;
  st.num_keypoints = 1 << 20;
  st.score_threshold = o.stability.shi_threshold;
  const auto cands = Detector::Create(st)->Detect(img).keypoints;  // S descending, raster ties
  ASSERT_GT(static_cast<int>(cands.size()), k);
  EXPECT_EQ(ss->last_timings().num_candidates, static_cast<int>(cands.size()));
  std::vector<cv::Point> pixels;
  pixels.reserve(cands.size());
  for (const auto& c : cands) pixels.push_back(KeypointPixel(c, img.cols, img.rows));
  auto scorer = StabilityScorer::Create(o.stability);
  const auto homs = HomographySampler(o.stability).Sample();
  const auto expected = scorer->Compute(img, pixels, homs);
  std::vector<int> order(cands.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    return expected.lambda[a] < expected.lambda[b];
  });

  ASSERT_EQ(det.keypoints.size(), static_cast<size_t>(k));  // exactly k
  for (int i = 0; i < k; ++i) {
    const Keypoint& got = det.keypoints[i];
    const Keypoint& want = cands[order[i]];
    EXPECT_EQ(got.x, want.x) << i;
    EXPECT_EQ(got.y, want.y) << i;
    EXPECT_EQ(got.stability, expected.lambda[order[i]]) << i;
    EXPECT_EQ(got.base_score, want.base_score) << i;
    EXPECT_GT(got.base_score, o.stability.shi_threshold);
    EXPECT_FLOAT_EQ(got.score, std::exp(-got.stability));
    if (i > 0) {
      EXPECT_LE(det.keypoints[i - 1].stability, got.stability);
    }
  }
  // Same detector, same image: same result (fixed homography set).
  const Detection again = ss->Detect(img);
  ASSERT_EQ(again.keypoints.size(), det.keypoints.size());
  for (size_t i = 0; i < det.keypoints.size(); ++i)
    EXPECT_EQ(again.keypoints[i].stability, det.keypoints[i].stability);
}

TEST(StabilityDetector, RsStSortsByRepeatabilityThenLambda) {
  const cv::Mat img = Scene(80, 100);
  auto rs = Detector::Create(Options(DetectorKind::kRsSt, 30));
  const auto kps = rs->Detect(img).keypoints;
  ASSERT_EQ(kps.size(), 30u);
  for (size_t i = 1; i < kps.size(); ++i) {
    EXPECT_GE(kps[i - 1].score, kps[i].score) << i;
    if (kps[i - 1].score == kps[i].score) {
      EXPECT_LE(kps[i - 1].stability, kps[i].stability) << i;
    }
  }
  for (const auto& k : kps) {
    EXPECT_GE(k.score, 0.0f);
    EXPECT_LE(k.score, 1.0f);
    EXPECT_FALSE(std::isnan(k.stability));
    EXPECT_GE(k.x, 0.0f);
    EXPECT_LT(k.x, 100.0f);
  }
}

// Fewer candidates than k: all of them, never padded; a flat image has none.
TEST(StabilityDetector, NeverPads) {
  cv::Mat img(40, 40, CV_8UC1, cv::Scalar(100));
  cv::rectangle(img, cv::Rect(12, 12, 14, 14), cv::Scalar(230), cv::FILLED);
  auto ss = Detector::Create(Options(DetectorKind::kSsSt, 500));
  const auto det = ss->Detect(img);
  EXPECT_EQ(static_cast<int>(det.keypoints.size()), ss->last_timings().num_candidates);
  EXPECT_GE(det.keypoints.size(), 4u);  // the square's corners
  EXPECT_LT(det.keypoints.size(), 500u);
  EXPECT_TRUE(ss->Detect(cv::Mat(20, 30, CV_8UC1, cv::Scalar(7))).keypoints.empty());
  EXPECT_THROW(ss->Detect(cv::Mat()), InvalidArgument);
}

}  // namespace
}  // namespace ness
