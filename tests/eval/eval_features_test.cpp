// SPDX-License-Identifier: MIT
// FeatureExtractor options: score_threshold is validated, keeps exactly the candidates of the
// unthresholded run whose base score exceeds it, and is part of the feature-cache signature.
// The OpenCV baselines give exactly k distinct keypoints on a dim, low-contrast photo (where
// OpenCV's default thresholds leave few or none), and on a normal photo the same k as their
// default thresholds do when those leave k or more; their settings are reported. SS-ST gets its
// saliency threshold and keeps the detector's order.
#include "ness/eval/eval_features.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/features2d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <set>
#include <utility>

#include "ness/detector.hpp"

#include "libness/src/eval/feature_cache.hpp"
#include "tests/test_util.hpp"

namespace ness {
namespace {

// 8-bit noise of the test's seed, blurred (sigma 1.2) into blob-like corners.
cv::Mat BlurredNoise(int rows, int cols) {
  auto rng = test::TestRng();
  std::uniform_int_distribution<int> u(0, 255);
  cv::Mat img(rows, cols, CV_8U);
  for (int k = 0; k < img.rows * img.cols; ++k) img.data[k] = static_cast<uchar>(u(rng));
  cv::GaussianBlur(img, img, cv::Size(0, 0), 1.2);
  return img;
}

TEST(FeatureOptions, ScoreThresholdMustBeFiniteAndNonNegative) {
  FeatureOptions o;
  std::string error;
  EXPECT_TRUE(o.Check(&error)) << error;
  test::ExpectRejectsNegativeAndNonFinite(
      o, &FeatureOptions::score_threshold, "score_threshold", -1e-3f);
}

TEST(FeatureOptions, ScoreThresholdIsInTheCacheSignature) {
  FeatureOptions a, b;
  b.score_threshold = 0.005f;
  EXPECT_NE(eval::FeatureSignature(a), eval::FeatureSignature(b));
}

TEST(FeatureExtractor, ScoreThresholdKeepsTheCandidatesAboveIt) {
  const cv::Mat img = BlurredNoise(96, 128);
  FeatureOptions o;
  o.detector = "shi-tomasi";
  o.descriptor = "sift";
  o.num_keypoints = 100000;  // every candidate
  const Features all = FeatureExtractor::Create(o)->Extract(img);
  ASSERT_GT(all.points.size(), 100u);
  std::vector<float> s = all.scores;
  std::nth_element(s.begin(), s.begin() + s.size() / 2, s.end());
  o.score_threshold = s[s.size() / 2];
  const Features kept = FeatureExtractor::Create(o)->Extract(img);
  size_t want = 0;
  for (size_t i = 0; i < all.points.size(); ++i) want += all.scores[i] > o.score_threshold;
  ASSERT_EQ(kept.points.size(), want);
  for (size_t i = 0, j = 0; i < all.points.size(); ++i) {
    if (!(all.scores[i] > o.score_threshold)) continue;
    EXPECT_EQ(kept.points[j], all.points[i]);
    EXPECT_EQ(kept.scores[j], all.scores[i]);
    ++j;
  }
}

// The bundled photo at 640 x 480, its contrast scaled by `contrast` about mid-grey, with a small
// black-and-white block (a high-contrast object in a dim scene: it sets the best corner that a
// relative quality level is measured against).
cv::Mat LowContrastPhoto(double contrast) {
  cv::Mat g = cv::imread(test::SourceDir() + "/data/images/building.jpg", cv::IMREAD_GRAYSCALE);
  EXPECT_FALSE(g.empty()) << "data/images/building.jpg missing";
  if (g.empty()) return g;
  cv::resize(g, g, cv::Size(640, 480), 0, 0, cv::INTER_AREA);
  cv::Mat low;
  g.convertTo(low, CV_8U, contrast, 128 * (1 - contrast));
  cv::rectangle(low, cv::Rect(20, 20, 30, 30), cv::Scalar(0), cv::FILLED);
  cv::rectangle(low, cv::Rect(35, 35, 15, 15), cv::Scalar(255), cv::FILLED);
  cv::rectangle(low, cv::Rect(20, 35, 15, 15), cv::Scalar(255), cv::FILLED);
  return low;
}

size_t DistinctLocations(const std::vector<cv::Point2f>& points) {
  std::set<std::pair<float, float>> s;
  for (const auto& p : points) s.emplace(p.x, p.y);
  return s.size();
}

// At 5 % contrast (12 grey levels) OpenCV's defaults keep a handful of SIFT / AKAZE / ORB
// points and under 2048 Shi-Tomasi corners; the floor thresholds give exactly k = 2048.
TEST(FeatureExtractor, OpenCvBaselinesGiveExactlyKOnALowContrastPhoto) {
  const cv::Mat img = LowContrastPhoto(0.05);
  ASSERT_FALSE(img.empty());
  double lo = 0, hi = 0;
  cv::minMaxLoc(img(cv::Rect(60, 60, 560, 400)), &lo, &hi);
  ASSERT_LE(hi - lo, 13.0);  // the photo part really is low-contrast
  const int k = 2048;
  for (const char* name : {"sift", "akaze", "cv-shi-tomasi", "orb"}) {
    FeatureOptions o;
    o.detector = name;
    o.num_keypoints = k;
    const Features f = FeatureExtractor::Create(o)->Extract(img);
    EXPECT_EQ(f.points.size(), static_cast<size_t>(k)) << name;
    EXPECT_EQ(DistinctLocations(f.points), f.points.size()) << name << ": one per location";
    EXPECT_EQ(f.descriptors.rows, static_cast<int>(f.points.size())) << name;
    for (size_t i = 1; i < f.scores.size(); ++i) ASSERT_GE(f.scores[i - 1], f.scores[i]) << name;
  }
}

// The k strongest of OpenCV at its default thresholds, one per location, by the same order
// (response descending, then raster), computed here from OpenCV directly.
std::vector<cv::Point2f> DefaultTopK(const std::string& name, const cv::Mat& gray, int k) {
  std::vector<cv::KeyPoint> kps;
  if (name == "sift") {
    cv::SIFT::create()->detect(gray, kps);
  } else if (name == "akaze") {
    cv::AKAZE::create()->detect(gray, kps);
  } else {
    std::vector<cv::Point2f> corners;
    cv::goodFeaturesToTrack(gray, corners, k, 0.01, 2.0, cv::noArray(), 3);
    return corners;
  }
  std::stable_sort(kps.begin(), kps.end(), [](const cv::KeyPoint& a, const cv::KeyPoint& b) {
    if (a.response != b.response) return a.response > b.response;
    return a.pt.y != b.pt.y ? a.pt.y < b.pt.y : a.pt.x < b.pt.x;
  });
  std::vector<cv::Point2f> out;
  std::set<std::pair<float, float>> seen;
  for (const auto& kp : kps)
    if (static_cast<int>(out.size()) < k && seen.emplace(kp.pt.x, kp.pt.y).second)
      out.push_back(kp.pt);
  return out;
}

// Lowering a threshold only adds weaker candidates: on the full-contrast photo, where the
// defaults leave more than k, the same k points come out.
TEST(FeatureExtractor, FloorThresholdsKeepTheDefaultsTopKWhereTheyHaveK) {
  const cv::Mat img = LowContrastPhoto(1.0);
  ASSERT_FALSE(img.empty());
  const int k = 800;
  for (const char* name : {"sift", "akaze", "cv-shi-tomasi"}) {
    const auto want = DefaultTopK(name, img, k);
    ASSERT_EQ(want.size(), static_cast<size_t>(k)) << name << ": the defaults must have k";
    FeatureOptions o;
    o.detector = name;
    o.num_keypoints = k;
    o.descriptor = "sift";
    const Features f = FeatureExtractor::Create(o)->Extract(img);
    ASSERT_EQ(f.points.size(), want.size()) << name;
    std::set<std::pair<float, float>> a, b;
    for (const auto& p : f.points) a.emplace(p.x, p.y);
    for (const auto& p : want) b.emplace(p.x, p.y);
    EXPECT_EQ(a, b) << name;
  }
}

TEST(FeatureOptions, StabilitySaliencyThresholdIsValidatedReportedAndInTheSignature) {
  FeatureOptions o;
  o.detector = "ss-st";
  std::string error;
  EXPECT_FLOAT_EQ(o.stability_saliency_threshold, 0.003f);
  EXPECT_TRUE(o.Check(&error)) << error;
  EXPECT_EQ(o.EffectiveSettings().numeric.at("stability_saliency_threshold"), 0.003);  // as set
  FeatureOptions b = o;
  b.stability_saliency_threshold = 0.01f;
  EXPECT_NE(eval::FeatureSignature(o), eval::FeatureSignature(b));
  for (float bad : {-1e-3f, std::numeric_limits<float>::quiet_NaN()}) {
    b.stability_saliency_threshold = bad;
    EXPECT_FALSE(b.Check(&error));
    EXPECT_NE(error.find("stability_saliency_threshold"), std::string::npos) << error;
  }
}

// FeatureExtractor hands the saliency threshold to SS-ST and keeps the detector's order (the
// salient group first): the same points as ness::Detector with that threshold.
TEST(FeatureExtractor, SsStUsesTheSaliencyThresholdAndKeepsTheDetectorsOrder) {
  const cv::Mat img = BlurredNoise(72, 96);
  FeatureOptions st;
  st.descriptor = "sift";
  st.num_keypoints = 100000;
  std::vector<float> s = FeatureExtractor::Create(st)->Extract(img).scores;  // S of every candidate
  ASSERT_GT(s.size(), 40u);
  std::nth_element(s.begin(), s.begin() + s.size() / 2, s.end());
  std::vector<std::vector<cv::Point2f>> results;
  for (float t : {0.0f, s[s.size() / 2]}) {
    FeatureOptions o = st;
    o.detector = "ss-st";
    o.num_keypoints = 30;
    o.stability_saliency_threshold = t;
    const Features f = FeatureExtractor::Create(o)->Extract(img);
    DetectorOptions d;
    d.kind = DetectorKind::kSsSt;
    d.num_keypoints = o.num_keypoints;
    d.stability_saliency_threshold = t;
    std::vector<cv::Point2f> want;
    for (const auto& k : Detector::Create(d)->Detect(img).keypoints)
      want.push_back(ToOpenCvPoint(k));
    EXPECT_EQ(f.points, want) << "threshold " << t;
    results.push_back(f.points);
  }
  EXPECT_NE(results[0], results[1]);  // the threshold matters on this image
}

TEST(FeatureOptions, EffectiveSettingsAreReportedAndInTheCacheSignature) {
  FeatureOptions o;
  o.detector = "sift";
  const DetectorSettings sift = o.EffectiveSettings();
  EXPECT_EQ(sift.numeric.at("sift_contrast_threshold"), 0.0);
  EXPECT_EQ(sift.numeric.at("sift_edge_threshold"), 10.0);
  EXPECT_FALSE(sift.text.at("selection").empty());
  EXPECT_NE(eval::FeatureSignature(o).find("sift_contrast_threshold=0"), std::string::npos);
  o.detector = "akaze";
  EXPECT_EQ(o.EffectiveSettings().numeric.at("akaze_threshold"), 0.0);
  o.detector = "orb";
  EXPECT_EQ(o.EffectiveSettings().numeric.at("orb_fast_threshold"), 0.0);
  o.detector = "cv-shi-tomasi";
  EXPECT_LE(o.EffectiveSettings().numeric.at("gftt_quality_level"), 1e-9);
  o.detector = "shi-tomasi";
  EXPECT_EQ(o.EffectiveSettings().numeric.at("nms_size"), 5.0);
}

}  // namespace
}  // namespace ness
