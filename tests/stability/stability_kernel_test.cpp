// SPDX-License-Identifier: MIT
// kernels/stability/stability.cl through host::StabilityLauncher against the double reference
// (tests/reference/stability_reference): patches, argmax (disagreements only at ties, which are
// counted and reported), lambda and RS; identity / integer-translation resampling exactness;
// edge cases (image border, n = 1, m = 1, n not a multiple of the lane count, 1 x 1 image).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <opencv2/imgproc.hpp>

#include "ness/error.hpp"
#include "ness/stability.hpp"

#include "host/launch/stability.hpp"
#include "tests/reference/stability_reference.hpp"
#include "tests/test_util.hpp"

namespace ness {
namespace {

using host::StabilityGeometry;
using host::StabilityKeypoint;

// Smooth random texture in [0, 1] (blurred uniform noise, stretched), plus a few sharp squares.
cv::Mat TestImage(int rows, int cols, std::mt19937& rng) {
  cv::Mat smooth = test::BlurredUniformNoise(rows, cols, 1.f, 1.2, rng);
  cv::normalize(smooth, smooth, 0.05, 0.95, cv::NORM_MINMAX);
  for (int i = 0; i < 3; ++i) {
    const int x = std::uniform_int_distribution<int>(0, cols - 1)(rng);
    const int y = std::uniform_int_distribution<int>(0, rows - 1)(rng);
    cv::rectangle(smooth, cv::Rect(x, y, 6, 5), cv::Scalar(0.9), cv::FILLED);
  }
  return smooth;
}

std::vector<cv::Point> TestKeypoints(int n, int rows, int cols, std::mt19937& rng) {
  // Image corners and edges first (zero padding), then random pixels.
  std::vector<cv::Point> pts = {
      {0, 0}, {cols - 1, rows - 1}, {cols - 1, 0}, {0, rows - 1}, {1, rows / 2}, {cols / 2, 2}};
  std::uniform_int_distribution<int> ux(0, cols - 1), uy(0, rows - 1);
  while (static_cast<int>(pts.size()) < n) pts.push_back({ux(rng), uy(rng)});
  pts.resize(n);
  return pts;
}

std::vector<StabilityKeypoint> ToKeys(const std::vector<cv::Point>& pts, int image = 0) {
  std::vector<StabilityKeypoint> keys;
  keys.reserve(pts.size());
  for (const auto& p : pts) keys.push_back({image, p.x, p.y});
  return keys;
}

std::vector<Homography> Sampled(int m, uint64_t seed) {
  StabilityOptions o;
  o.num_homographies = m;
  o.seed = seed;
  return HomographySampler(o).Sample();
}

struct Case {
  int vec;
  int per_chunk;  // 0: all homographies in one chunk
  int rows, cols, n, m;
  bool checker = false;  // 8 x 8 checkerboard: flat areas and symmetric corners, many ties
};

cv::Mat Checker(int rows, int cols) {
  cv::Mat m(rows, cols, CV_32FC1);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) m.at<float>(r, c) = ((r / 8 + c / 8) % 2) ? 0.8f : 0.2f;
  return m;
}

std::string CaseName(const ::testing::TestParamInfo<Case>& info) {
  const Case& c = info.param;
  return "vec" + std::to_string(c.vec) + "_chunk" + std::to_string(c.per_chunk) + "_" +
         std::to_string(c.cols) + "x" + std::to_string(c.rows) + "_n" + std::to_string(c.n) + "_m" +
         std::to_string(c.m) + (c.checker ? "_checker" : "");
}

class StabilityKernel : public ::testing::TestWithParam<Case> {};

// Kernel vs reference. A pair (keypoint, homography) may pick another argmax than the
// reference only at a tie: an exact tie of the double scores, or a near-tie within float
// precision (|dS| <= 1e-5 max |S| + 1e-10). Any other disagreement fails. lambda and RS are then
// compared with the reference rerun on the kernel's argmax: 1e-4 relative (+1e-6 px^2 absolute,
// for lambda = 0).
TEST_P(StabilityKernel, MatchesReference) {
  const Case c = GetParam();
  auto rng = test::TestRng();
  const cv::Mat image = c.checker ? Checker(c.rows, c.cols) : TestImage(c.rows, c.cols, rng);
  const auto pts = TestKeypoints(c.n, c.rows, c.cols, rng);
  const auto homs = Sampled(c.m, test::TestSeed());
  const StabilityGeometry geo{5, 2, 19};
  host::StabilityLaunchConfig config;
  config.vec = c.vec;
  config.homographies_per_chunk = c.per_chunk;
  config.debug = true;
  host::StabilityLauncher launcher(test::TestRuntime(), geo, config);
  const auto tables = host::BuildStabilityTables(homs, geo, 0.5);
  const auto got = launcher.Run({image}, ToKeys(pts), tables);
  const auto ref = reference::StabilityReference(image, pts, homs, 5, 2, 19, 0.5);
  ASSERT_EQ(got.lambda.size(), static_cast<size_t>(c.n));
  ASSERT_EQ(got.argmax.size(), static_cast<size_t>(c.n) * c.m);

  double max_patch_err = 0;
  for (size_t i = 0; i < ref.patches.size(); ++i)
    max_patch_err = std::max(max_patch_err, std::abs(ref.patches[i] - got.patches[i]));
  EXPECT_LT(max_patch_err, 1e-5) << "resampled patches";

  int exact_ties = 0, near_ties = 0;
  std::vector<int> kernel_argmax(got.argmax.begin(), got.argmax.end());
  for (size_t pair = 0; pair < kernel_argmax.size(); ++pair) {
    const int ka = kernel_argmax[pair];
    const int ra = ref.argmax[pair];
    ASSERT_LT(ka, 25);
    if (ka == ra) continue;
    const double* s = &ref.central_scores[pair * 25];
    double max_abs = 0;
    for (int i = 0; i < 25; ++i) max_abs = std::max(max_abs, std::abs(s[i]));
    const double gap = s[ra] - s[ka];
    if (gap == 0) {
      ++exact_ties;
    } else if (gap <= 1e-5 * max_abs + 1e-10) {
      ++near_ties;
    } else {
      ADD_FAILURE() << "keypoint " << pair / c.m << " homography " << pair % c.m
                    << ": kernel argmax " << ka << " (S " << s[ka] << "), reference " << ra
                    << " (S " << s[ra] << ")";
    }
  }
  std::printf("[ ties     ] %s: %d exact ties, %d float near-ties in %zu pairs\n",
              CaseName({c, 0}).c_str(),
              exact_ties,
              near_ties,
              kernel_argmax.size());
  RecordProperty("exact_ties", exact_ties);
  RecordProperty("near_ties", near_ties);

  const auto forced =
      reference::StabilityReference(image, pts, homs, 5, 2, 19, 0.5, &kernel_argmax);
  for (int k = 0; k < c.n; ++k) {
    EXPECT_NEAR(got.lambda[k], forced.lambda[k], 1e-4 * forced.lambda[k] + 1e-6)
        << "keypoint " << k << " at " << pts[k];
    EXPECT_NEAR(got.repeatability[k], forced.repeatability[k], 1e-6) << "keypoint " << k;
    if (exact_ties + near_ties == 0) {
      EXPECT_EQ(forced.lambda[k], ref.lambda[k]);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Shapes,
                         StabilityKernel,
                         ::testing::Values(Case{16, 0, 53, 67, 37, 13},
                                           Case{16, 3, 40, 31, 17, 7},
                                           Case{1, 0, 29, 30, 9, 5},
                                           Case{1, 2, 21, 25, 5, 5},
                                           Case{16, 0, 32, 32, 1, 1},
                                           Case{1, 0, 1, 1, 1, 3},
                                           Case{16, 0, 40, 40, 24, 12, true}),
                         CaseName);

// Identity and integer translations resample the image pixels exactly, zero outside.
TEST(StabilityKernelResampling, IdentityAndIntegerTranslationAreExact) {
  auto rng = test::TestRng();
  const cv::Mat image = TestImage(23, 19, rng);
  const std::vector<cv::Point> pts = {{0, 0}, {9, 11}, {18, 22}, {3, 20}, {17, 1}};
  std::vector<Homography> homs = {Homography::eye(),
                                  Homography(1, 0, 3, 0, 1, -2, 0, 0, 1),
                                  Homography(1, 0, -7, 0, 1, 5, 0, 0, 1)};
  const StabilityGeometry geo{5, 2, 19};
  host::StabilityLaunchConfig config;
  config.debug = true;
  host::StabilityLauncher launcher(test::TestRuntime(), geo, config);
  const auto got = launcher.Run({image}, ToKeys(pts), host::BuildStabilityTables(homs, geo, 0.5));
  const int p = 9, m = 3;
  for (size_t k = 0; k < pts.size(); ++k) {
    for (int j = 0; j < m; ++j) {
      for (int t = 0; t < p; ++t) {
        for (int s = 0; s < p; ++s) {
          const int row = pts[k].y + t - 4, col = pts[k].x + s - 4;
          const float expected = (row >= 0 && row < image.rows && col >= 0 && col < image.cols)
                                     ? image.at<float>(row, col)
                                     : 0.0f;
          ASSERT_EQ(got.patches[((k * m + j) * p + t) * p + s], expected)
              << "keypoint " << k << " homography " << j << " patch (" << s << ", " << t << ")";
        }
      }
    }
  }
}

// Keypoints of two images in one launch give the results of separate launches, and of the
// same keypoints split over several launches.
TEST(StabilityKernelBatch, TwoImagesMatchSeparateRuns) {
  auto rng = test::TestRng();
  const cv::Mat a = TestImage(30, 41, rng), b = TestImage(45, 28, rng);
  const auto pa = TestKeypoints(11, 30, 41, rng), pb = TestKeypoints(8, 45, 28, rng);
  const auto homs = Sampled(9, 7);
  const StabilityGeometry geo{5, 2, 19};
  host::StabilityLauncher launcher(test::TestRuntime(), geo);
  host::StabilityLaunchConfig small;
  small.max_keypoints_per_launch = 5;  // rounded up to one block of 16: two launches
  host::StabilityLauncher split(test::TestRuntime(), geo, small);
  const auto tables = host::BuildStabilityTables(homs, geo, 0.5);
  auto keys = ToKeys(pa, 0);
  for (const auto& k : ToKeys(pb, 1)) keys.push_back(k);
  const auto both = launcher.Run({a, b}, keys, tables);
  const auto only_a = launcher.Run({a}, ToKeys(pa), tables);
  const auto only_b = launcher.Run({b}, ToKeys(pb), tables);
  for (size_t k = 0; k < pa.size(); ++k) EXPECT_EQ(both.lambda[k], only_a.lambda[k]);
  for (size_t k = 0; k < pb.size(); ++k) EXPECT_EQ(both.lambda[pa.size() + k], only_b.lambda[k]);
  // 19 keypoints in launches of 16: the same values.
  const auto in_two = split.Run({a, b}, keys, tables);
  EXPECT_EQ(in_two.lambda, both.lambda);
  EXPECT_EQ(in_two.repeatability, both.repeatability);
}

TEST(StabilityKernelErrors, RejectsBadInput) {
  const StabilityGeometry geo{5, 2, 19};
  host::StabilityLauncher launcher(test::TestRuntime(), geo);
  const cv::Mat image(10, 10, CV_32FC1, cv::Scalar(0.5));
  const auto tables = host::BuildStabilityTables({Homography::eye()}, geo, 0.5);
  EXPECT_THROW(launcher.Run({image}, {{0, 10, 0}}, tables), InvalidArgument);
  EXPECT_THROW(launcher.Run({image}, {{1, 0, 0}}, tables), InvalidArgument);
  EXPECT_THROW(launcher.Run({cv::Mat(10, 10, CV_8UC1)}, {{0, 0, 0}}, tables), InvalidArgument);
  EXPECT_THROW(host::BuildStabilityTables({}, geo, 0.5), InvalidArgument);
  EXPECT_THROW(host::BuildStabilityTables({Homography::zeros()}, geo, 0.5), InvalidArgument);
  EXPECT_THROW(host::BuildStabilityTables({Homography(0.05, 0, 0, 0, 0.05, 0, 0, 0, 1)}, geo, 0.5),
               InvalidArgument);  // samples ~190 pixels away
  EXPECT_TRUE(launcher.Run({image}, {}, tables).lambda.empty());
}

}  // namespace
}  // namespace ness
