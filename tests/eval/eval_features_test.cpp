// SPDX-License-Identifier: MIT
// FeatureExtractor options: score_threshold is validated, keeps exactly the candidates of the
// unthresholded run whose base score exceeds it, and is part of the feature-cache signature.
#include "ness/eval_features.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>

#include "libness/src/eval/feature_cache.hpp"
#include "tests/test_util.hpp"

namespace ness {
namespace {

TEST(FeatureOptions, ScoreThresholdMustBeFiniteAndNonNegative) {
  FeatureOptions o;
  std::string error;
  EXPECT_TRUE(o.Check(&error)) << error;
  for (float bad :
       {-1e-3f, std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity()}) {
    o.score_threshold = bad;
    EXPECT_FALSE(o.Check(&error));
    EXPECT_NE(error.find("score_threshold"), std::string::npos) << error;
  }
}

TEST(FeatureOptions, ScoreThresholdIsInTheCacheSignature) {
  FeatureOptions a, b;
  b.score_threshold = 0.005f;
  EXPECT_NE(eval::FeatureSignature(a), eval::FeatureSignature(b));
}

TEST(FeatureExtractor, ScoreThresholdKeepsTheCandidatesAboveIt) {
  auto rng = test::TestRng();
  std::uniform_int_distribution<int> u(0, 255);
  cv::Mat img(96, 128, CV_8U);
  for (int k = 0; k < img.rows * img.cols; ++k) img.data[k] = static_cast<uchar>(u(rng));
  cv::GaussianBlur(img, img, cv::Size(0, 0), 1.2);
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

}  // namespace
}  // namespace ness
