// SPDX-License-Identifier: MIT
// SS-ST and RS-ST through ness::Detector: candidates, selection order and tie-breaks, the
// stability field, and agreement with the Shi-Tomasi detector's candidates scored by the public
// StabilityScorer on the same homographies: the salient candidates (S above the saliency
// threshold) first in stability order, then, when they are fewer than k, the others in
// stability order, so that exactly k come back wherever the image has k candidates.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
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
  // The saliency threshold: the authors' test-time 0.003 by default, finite and >= 0.
  o = Options(DetectorKind::kSsSt, 10);
  EXPECT_FLOAT_EQ(o.stability_saliency_threshold, 0.003f);
  EXPECT_TRUE(o.Check(&error)) << error;
  test::ExpectRejectsNegativeAndNonFinite(
      o, &DetectorOptions::stability_saliency_threshold, "stability_saliency_threshold", -1e-4f);
}

// Every NMS candidate of `img` (Shi-Tomasi, S > 0, integer pixels), S descending, raster ties.
std::vector<Keypoint> AllCandidates(const cv::Mat& img, const DetectorOptions& o) {
  DetectorOptions st = o;
  st.kind = DetectorKind::kShiTomasi;
  st.num_keypoints = 1 << 20;
  st.subpixel = false;
  return Detector::Create(st)->Detect(img).keypoints;
}

// The expected selection, recomputed on the host: lambda and RS of every candidate by the
// public scorer on the detector's homographies, then the salient candidates (S > threshold)
// sorted by the stability key, then the others sorted alike, k kept.
std::vector<int> ExpectedOrder(const cv::Mat& img,
                               const std::vector<Keypoint>& cands,
                               const DetectorOptions& o,
                               StabilityResult* scores) {
  std::vector<cv::Point> pixels;
  for (const auto& c : cands) pixels.push_back(KeypointPixel(c, img.cols, img.rows));
  *scores = StabilityScorer::Create(o.stability)
                ->Compute(img, pixels, HomographySampler(o.stability).Sample());
  const auto& lambda = scores->lambda;
  const auto& rs = scores->repeatability;
  auto before = [&](int a, int b) {
    const bool sa = cands[a].base_score > o.stability_saliency_threshold;
    const bool sb = cands[b].base_score > o.stability_saliency_threshold;
    if (sa != sb) return sa;
    if (o.kind == DetectorKind::kRsSt && rs[a] != rs[b]) return rs[a] > rs[b];
    if (lambda[a] != lambda[b]) return lambda[a] < lambda[b];
    // Ties: larger S, then raster order (row, then column).
    if (cands[a].base_score != cands[b].base_score)
      return cands[a].base_score > cands[b].base_score;
    if (cands[a].y != cands[b].y) return cands[a].y < cands[b].y;
    return cands[a].x < cands[b].x;
  };
  std::vector<int> order(cands.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), before);
  if (order.size() > static_cast<size_t>(o.num_keypoints)) order.resize(o.num_keypoints);
  return order;
}

// Fewer than k salient candidates but at least k in all: exactly k, the salient ones first in
// stability order, then the most stable of the others, as the host recomputation orders them.
TEST(StabilityDetector, ExactKWithSalientCandidatesFirst) {
  const cv::Mat img = Scene(96, 90);
  for (DetectorKind kind : {DetectorKind::kSsSt, DetectorKind::kRsSt}) {
    auto o = Options(kind, 1);
    o.subpixel = false;
    const auto cands = AllCandidates(img, o);
    ASSERT_GT(cands.size(), 60u);
    // A threshold with about a third of the candidates above it; k between the two counts.
    o.stability_saliency_threshold = cands[cands.size() / 3].base_score;
    size_t salient = 0;
    for (const auto& c : cands) salient += c.base_score > o.stability_saliency_threshold;
    ASSERT_GT(salient, 5u);
    o.num_keypoints = static_cast<int>(salient + (cands.size() - salient) / 2);
    auto det = Detector::Create(o);
    const auto got = det->Detect(img).keypoints;
    StabilityResult scores;
    const auto want = ExpectedOrder(img, cands, o, &scores);
    ASSERT_EQ(got.size(), static_cast<size_t>(o.num_keypoints)) << ToString(kind);
    ASSERT_EQ(want.size(), got.size());
    const DetectTimings t = det->last_timings();
    EXPECT_EQ(t.num_candidates, static_cast<int>(cands.size()));
    EXPECT_EQ(t.num_salient, static_cast<int>(salient));
    EXPECT_EQ(t.num_scored, static_cast<int>(cands.size()));  // too few salient: all scored
    for (size_t i = 0; i < got.size(); ++i) {
      const Keypoint& w = cands[want[i]];
      EXPECT_EQ(got[i].x, w.x) << ToString(kind) << " " << i;
      EXPECT_EQ(got[i].y, w.y) << ToString(kind) << " " << i;
      EXPECT_EQ(got[i].base_score, w.base_score) << i;
      EXPECT_EQ(got[i].stability, scores.lambda[want[i]]) << i;
      // The salient ones, and only they, come first.
      EXPECT_EQ(got[i].base_score > o.stability_saliency_threshold, i < salient) << i;
    }
  }
}

// Nothing salient (a dim copy of the scene: S scales with the contrast squared): still k, in
// stability order, each with its base score below the threshold for callers to filter on.
TEST(StabilityDetector, ExactKOnALowContrastImage) {
  cv::Mat img = Scene(96, 90);
  img = 0.3 + 0.05 * (img - 0.3);
  auto o = Options(DetectorKind::kSsSt, 50);
  o.subpixel = false;
  const auto cands = AllCandidates(img, o);
  ASSERT_GE(cands.size(), 50u);
  ASSERT_LE(cands.front().base_score, o.stability_saliency_threshold);
  auto det = Detector::Create(o);
  const auto got = det->Detect(img).keypoints;
  StabilityResult scores;
  const auto want = ExpectedOrder(img, cands, o, &scores);
  ASSERT_EQ(got.size(), 50u);
  EXPECT_EQ(det->last_timings().num_salient, 0);
  for (size_t i = 0; i < got.size(); ++i) {
    EXPECT_EQ(got[i].x, cands[want[i]].x) << i;
    EXPECT_EQ(got[i].y, cands[want[i]].y) << i;
    EXPECT_EQ(got[i].stability, scores.lambda[want[i]]) << i;
    EXPECT_GT(got[i].base_score, 0.0f);
    EXPECT_LE(got[i].base_score, o.stability_saliency_threshold);
    if (i > 0) {
      EXPECT_LE(got[i - 1].stability, got[i].stability) << i;
    }
  }
}

// At least k salient candidates: SS-ST = every Shi-Tomasi NMS candidate with S above the
// saliency threshold, scored by lambda, k smallest kept; the others are never scored.
TEST(StabilityDetector, SsStMatchesScoredShiTomasiCandidates) {
  const cv::Mat img = Scene(96, 90);
  const int k = 25;
  auto o = Options(DetectorKind::kSsSt, k);
  o.subpixel = false;
  // Every candidate of this scene is above 0.003: a threshold at the median S leaves some out.
  const auto all = AllCandidates(img, o);
  o.stability_saliency_threshold = all[all.size() / 2].base_score;
  auto ss = Detector::Create(o);
  const Detection det = ss->Detect(img);

  DetectorOptions st = o;
  st.kind = DetectorKind::kShiTomasi;
  st.num_keypoints = 1 << 20;
  st.score_threshold = o.stability_saliency_threshold;
  const auto cands = Detector::Create(st)->Detect(img).keypoints;  // S descending, raster ties
  ASSERT_GT(static_cast<int>(cands.size()), k);
  const DetectTimings t = ss->last_timings();
  EXPECT_EQ(t.num_salient, static_cast<int>(cands.size()));
  EXPECT_EQ(t.num_scored, t.num_salient);
  EXPECT_GT(t.num_candidates, t.num_salient);  // the non-salient ones exist, unscored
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
    EXPECT_GT(got.base_score, o.stability_saliency_threshold);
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
