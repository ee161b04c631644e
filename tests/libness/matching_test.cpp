// SPDX-License-Identifier: MIT
// Tests of ness::MatchDescriptors / FindTwoNearest against the naive double reference in
// tests/reference/matching_reference.hpp, on random descriptors, edge sizes and hand cases.
#include "ness/matching.hpp"

#include <gtest/gtest.h>

#include "ness/error.hpp"

#include "tests/reference/matching_reference.hpp"
#include "tests/test_util.hpp"

namespace ness {
namespace {

cv::Mat RandomDescriptors(int rows, int cols, std::mt19937& rng) {
  cv::Mat m(rows, cols, CV_32F);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) m.at<float>(r, c) = u(rng);
  return m;
}

// d2 = noisy copies of a random permutation of d1 rows plus distractors, so that many
// matches exist and the ratio test has real work to do.
void MakePair(int n1, int n2, int dim, std::mt19937& rng, cv::Mat* d1, cv::Mat* d2) {
  *d1 = RandomDescriptors(n1, dim, rng);
  *d2 = RandomDescriptors(n2, dim, rng);
  std::normal_distribution<float> noise(0.f, 0.08f);
  for (int j = 0; j < std::min(n1, n2) / 2; ++j) {
    const int i = (j * 7 + 3) % n1;
    for (int c = 0; c < dim; ++c) d2->at<float>(j, c) = d1->at<float>(i, c) + noise(rng);
  }
}

void ExpectSame(const std::vector<Match>& got, const std::vector<reference::RefMatch>& want) {
  ASSERT_EQ(got.size(), want.size());
  for (size_t k = 0; k < got.size(); ++k) {
    EXPECT_EQ(got[k].index1, want[k].index1) << "match " << k;
    EXPECT_EQ(got[k].index2, want[k].index2) << "match " << k;
    EXPECT_NEAR(got[k].distance, want[k].distance, 1e-5 * (1 + want[k].distance));
  }
}

TEST(MatchDescriptors, MatchesReferenceOnRandomData) {
  auto rng = test::TestRng();
  const int sizes[][3] = {
      {1, 1, 4}, {1, 5, 3}, {5, 1, 3}, {2, 2, 1}, {37, 53, 16}, {300, 211, 128}, {513, 700, 64}};
  for (const auto& s : sizes) {
    cv::Mat d1, d2;
    MakePair(s[0], s[1], s[2], rng, &d1, &d2);
    for (double ratio : {0.8, 0.95, 1.0}) {
      MatchOptions opt;
      opt.ratio = ratio;
      SCOPED_TRACE(testing::Message() << s[0] << "x" << s[1] << "x" << s[2] << " r=" << ratio);
      ExpectSame(MatchDescriptors(d1, d2, opt), reference::MatchMutualRatio(d1, d2, ratio, true));
    }
    MatchOptions no_ratio;
    no_ratio.use_ratio = false;
    ExpectSame(MatchDescriptors(d1, d2, no_ratio), reference::MatchMutualRatio(d1, d2, 1.0, false));
  }
}

TEST(MatchDescriptors, ResultIndependentOfThreadCount) {
  auto rng = test::TestRng();
  cv::Mat d1, d2;
  MakePair(900, 800, 32, rng, &d1, &d2);
  MatchOptions one;
  one.num_threads = 1;
  one.ratio = 0.9;
  MatchOptions many = one;
  many.num_threads = 7;
  auto a = MatchDescriptors(d1, d2, one);
  auto b = MatchDescriptors(d1, d2, many);
  ASSERT_EQ(a.size(), b.size());
  ASSERT_GT(a.size(), 100u);
  for (size_t k = 0; k < a.size(); ++k) {
    EXPECT_EQ(a[k].index1, b[k].index1);
    EXPECT_EQ(a[k].index2, b[k].index2);
    EXPECT_EQ(a[k].distance, b[k].distance);
  }
}

TEST(MatchDescriptors, HandCaseRatioIsOnDistancesNotSquares) {
  // 1-D descriptors: image 1 {0}, image 2 {3, 5}. d1 = 3, d2 = 5: ratio 0.6 (squared 0.36).
  cv::Mat d1 = (cv::Mat_<float>(1, 1) << 0.f);
  cv::Mat d2 = (cv::Mat_<float>(2, 1) << 3.f, 5.f);
  MatchOptions opt;
  opt.ratio = 0.61;  // passes 0.6 < 0.61 (only one row in image 1: reverse side passes)
  auto m = MatchDescriptors(d1, d2, opt);
  ASSERT_EQ(m.size(), 1u);
  EXPECT_EQ(m[0].index2, 0);
  EXPECT_FLOAT_EQ(m[0].distance, 3.f);
  opt.ratio = 0.59;  // fails; a squared comparison against r (0.36 < 0.59) would wrongly pass
  EXPECT_TRUE(MatchDescriptors(d1, d2, opt).empty());
}

TEST(MatchDescriptors, ReverseRatioAndMutualCheck) {
  // Image 1 {0, 0.1}, image 2 {0}: 2->1 nearest is row 0 (0) then row 1 (0.1): ratio 0 < r.
  // Row 1 of image 1 also has nn 0 but is not mutual.
  cv::Mat d1 = (cv::Mat_<float>(2, 1) << 0.f, 0.1f);
  cv::Mat d2 = (cv::Mat_<float>(1, 1) << 0.f);
  auto m = MatchDescriptors(d1, d2);
  ASSERT_EQ(m.size(), 1u);
  EXPECT_EQ(m[0].index1, 0);
  // Now image 2's best and second best are both at distance 0.5: the reverse ratio fails at r=1.
  cv::Mat e1 = (cv::Mat_<float>(2, 1) << -0.5f, 0.5f);
  EXPECT_TRUE(MatchDescriptors(e1, d2).empty());
  MatchOptions no_ratio;
  no_ratio.use_ratio = false;
  EXPECT_EQ(MatchDescriptors(e1, d2, no_ratio).size(), 1u);  // tie: lower index wins
  EXPECT_EQ(MatchDescriptors(e1, d2, no_ratio)[0].index1, 0);
}

TEST(MatchDescriptors, EmptyAndInvalidInputs) {
  cv::Mat d = cv::Mat::ones(3, 4, CV_32F);
  EXPECT_TRUE(MatchDescriptors(cv::Mat(), d).empty());
  EXPECT_TRUE(MatchDescriptors(d, cv::Mat()).empty());
  EXPECT_THROW(MatchDescriptors(d, cv::Mat::ones(3, 5, CV_32F)), InvalidArgument);
  EXPECT_THROW(MatchDescriptors(d, cv::Mat::ones(3, 4, CV_8U)), InvalidArgument);
  MatchOptions bad;
  bad.ratio = 0;
  std::string error;
  EXPECT_FALSE(bad.Check(&error));
  EXPECT_NE(error.find("ratio"), std::string::npos);
  EXPECT_THROW(MatchDescriptors(d, d, bad), InvalidArgument);
  bad.ratio = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(bad.Check(nullptr));
}

TEST(FindTwoNearest, MatchesBruteForce) {
  auto rng = test::TestRng();
  cv::Mat q = RandomDescriptors(97, 8, rng), r = RandomDescriptors(41, 8, rng);
  auto nn = FindTwoNearest(q, r, 3);
  for (int i = 0; i < q.rows; ++i) {
    std::vector<std::pair<double, int>> d;
    for (int j = 0; j < r.rows; ++j) d.push_back({cv::norm(q.row(i), r.row(j), cv::NORM_L2), j});
    std::sort(d.begin(), d.end());
    EXPECT_EQ(nn.first[i], d[0].second);
    EXPECT_EQ(nn.second[i], d[1].second);
    EXPECT_NEAR(nn.first_distance[i], d[0].first, 1e-5);
    EXPECT_NEAR(nn.second_distance[i], d[1].first, 1e-5);
  }
}

}  // namespace
}  // namespace ness
