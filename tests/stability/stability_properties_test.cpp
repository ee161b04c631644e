// SPDX-License-Identifier: MIT
// Properties of the stability score on synthetic images (docs/algorithm.md section 5): a sharp
// isolated corner is more stable than a point on a straight edge and than Shi-Tomasi maxima in
// noise; lambda = 0 under identity homographies at 5x5 maxima of S (|offset|^2 elsewhere);
// invariance to adding a constant to the image (away from the image border).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <opencv2/imgproc.hpp>

#include "ness/stability.hpp"

#include "host/launch/stability.hpp"
#include "tests/reference/stability_reference.hpp"
#include "tests/test_util.hpp"

namespace ness {
namespace {

std::vector<double> ToDouble(const cv::Mat& m) {
  std::vector<double> v(m.total());
  for (int r = 0; r < m.rows; ++r)
    for (int c = 0; c < m.cols; ++c) v[(size_t)r * m.cols + c] = m.at<float>(r, c);
  return v;
}

// Pixel of the largest S inside `roi`.
cv::Point ArgmaxIn(const std::vector<double>& s, int cols, const cv::Rect& roi) {
  cv::Point best = roi.tl();
  for (int r = roi.y; r < roi.y + roi.height; ++r)
    for (int c = roi.x; c < roi.x + roi.width; ++c)
      if (s[(size_t)r * cols + c] > s[(size_t)best.y * cols + best.x]) best = {c, r};
  return best;
}

// Pixels of `roi` that are the strict maximum of S over their 5x5 neighbourhood, with S > min_s.
std::vector<cv::Point> StrictMaxima(const std::vector<double>& s,
                                    int rows,
                                    int cols,
                                    const cv::Rect& roi,
                                    double min_s,
                                    double ratio = 1.0) {
  std::vector<cv::Point> out;
  for (int r = roi.y; r < roi.y + roi.height; ++r) {
    for (int c = roi.x; c < roi.x + roi.width; ++c) {
      const double v = s[(size_t)r * cols + c];
      if (v <= min_s) continue;
      bool strict = true;
      for (int dr = -2; dr <= 2 && strict; ++dr) {
        for (int dc = -2; dc <= 2 && strict; ++dc) {
          const int rr = r + dr, cc = c + dc;
          if ((dr || dc) && rr >= 0 && cc >= 0 && rr < rows && cc < cols &&
              !(v > ratio * s[(size_t)rr * cols + cc]))
            strict = false;
        }
      }
      if (strict) out.push_back({c, r});
    }
  }
  return out;
}

TEST(StabilityProperties, CornerMoreStableThanEdgeAndNoise) {
  const int rows = 120, cols = 140;
  cv::Mat img(rows, cols, CV_32FC1, cv::Scalar(0.2f));
  cv::rectangle(img, cv::Rect(30, 30, 40, 40), cv::Scalar(0.8f), cv::FILLED);
  auto rng = test::TestRng();
  std::uniform_real_distribution<float> u(0.2f, 0.8f);
  const cv::Rect noise_roi(90, 20, 40, 80);
  for (int r = noise_roi.y; r < noise_roi.y + noise_roi.height; ++r)
    for (int c = noise_roi.x; c < noise_roi.x + noise_roi.width; ++c) img.at<float>(r, c) = u(rng);
  const auto s = reference::ShiTomasiReference(ToDouble(img), rows, cols);

  std::vector<cv::Point> corners = {ArgmaxIn(s, cols, {27, 27, 6, 6}),
                                    ArgmaxIn(s, cols, {67, 27, 6, 6}),
                                    ArgmaxIn(s, cols, {67, 67, 6, 6}),
                                    ArgmaxIn(s, cols, {27, 67, 6, 6})};
  // Points on the straight edges, mid-side: the pixel just inside the square.
  std::vector<cv::Point> edges = {{50, 30}, {45, 69}, {30, 52}, {69, 40}};
  const auto noise = StrictMaxima(s, rows, cols, {94, 24, 32, 72}, 1e-3);
  ASSERT_GE(noise.size(), 10u);

  StabilityOptions o;
  o.seed = test::TestSeed();
  auto scorer = StabilityScorer::Create(o);
  std::vector<cv::Point> all = corners;
  all.insert(all.end(), edges.begin(), edges.end());
  all.insert(all.end(), noise.begin(), noise.end());
  const auto result = scorer->Compute(img, all);
  std::vector<float> noise_lambda(result.lambda.begin() + 8, result.lambda.end());
  std::sort(noise_lambda.begin(), noise_lambda.end());
  const float noise_median = noise_lambda[noise_lambda.size() / 2];
  const float edge_min = *std::min_element(result.lambda.begin() + 4, result.lambda.begin() + 8);
  const float corner_max = *std::max_element(result.lambda.begin(), result.lambda.begin() + 4);
  std::printf("[ lambda   ] corners max %.4f, edges min %.4f, noise median %.4f (%zu points)\n",
              corner_max,
              edge_min,
              noise_median,
              noise.size());
  for (int i = 0; i < 4; ++i) {
    EXPECT_LT(result.lambda[i], edge_min) << "corner " << corners[i];
    EXPECT_LT(result.lambda[i], noise_median) << "corner " << corners[i];
    EXPECT_GT(result.repeatability[i], result.repeatability[4 + i]) << "corner " << corners[i];
  }
}

// With every homography the identity, the re-detected point is the argmax of the image's own S
// in the central 5x5 window: lambda = 0 at strict 5x5 maxima, |offset|^2 elsewhere.
TEST(StabilityProperties, IdentityHomographiesGiveZeroAtMaxima) {
  auto rng = test::TestRng();
  const int rows = 48, cols = 52;
  const cv::Mat img = test::BlurredUniformNoise(rows, cols, 1.f, 1.0, rng);
  const auto s = reference::ShiTomasiReference(ToDouble(img), rows, cols);
  // Interior (the patch's zero padding never reaches the central window's scores), and maxima
  // clear of float rounding (1.001 x every neighbour).
  const cv::Rect interior(3, 3, cols - 6, rows - 6);
  const auto maxima = StrictMaxima(s, rows, cols, interior, 0.0, 1.001);
  ASSERT_GE(maxima.size(), 5u);
  std::vector<cv::Point> others;
  others.reserve(20);
  for (int i = 0; i < 20; ++i)
    others.push_back({std::uniform_int_distribution<int>(4, cols - 5)(rng),
                      std::uniform_int_distribution<int>(4, rows - 5)(rng)});

  StabilityOptions o;
  auto scorer = StabilityScorer::Create(o);
  const std::vector<Homography> identity(7, Homography::eye());
  const auto at_max = scorer->Compute(img, maxima, identity);
  for (size_t k = 0; k < maxima.size(); ++k) {
    EXPECT_EQ(at_max.lambda[k], 0.0f) << maxima[k];
    EXPECT_EQ(at_max.repeatability[k], 1.0f) << maxima[k];
  }
  const auto at_other = scorer->Compute(img, others, identity);
  for (size_t k = 0; k < others.size(); ++k) {
    const cv::Point best = ArgmaxIn(s, cols, {others[k].x - 2, others[k].y - 2, 5, 5});
    const cv::Point e = best - others[k];
    EXPECT_NEAR(at_other.lambda[k], e.x * e.x + e.y * e.y, 1e-5) << others[k];
  }
}

// S depends on derivatives only: adding a constant changes nothing away from the image border
// (where the zero padding would see it). The double reference is checked exactly (up to 1e-9),
// the kernel per (keypoint, homography) argmax, allowing only float near-ties of the reference.
TEST(StabilityProperties, InvariantToAddingAConstant) {
  auto rng = test::TestRng();
  const int rows = 70, cols = 70;
  const cv::Mat img = test::BlurredUniformNoise(rows, cols, 0.5f, 1.3, rng);
  const cv::Mat brighter = img + 0.25f;
  std::vector<cv::Point> pts;
  pts.reserve(40);
  for (int i = 0; i < 40; ++i)
    pts.push_back({std::uniform_int_distribution<int>(20, cols - 21)(rng),
                   std::uniform_int_distribution<int>(20, rows - 21)(rng)});
  StabilityOptions o;
  o.num_homographies = 30;
  o.seed = test::TestSeed();
  const auto homs = HomographySampler(o).Sample();
  const host::StabilityGeometry geo{5, 2, 19};
  const auto tables = host::BuildStabilityTables(homs, geo, 0.5);
  ASSERT_LT(tables.radius, 20) << "keypoints must be farther than the radius from the border";

  const auto ref_a = reference::StabilityReference(img, pts, homs, 5, 2, 19, 0.5);
  const auto ref_b = reference::StabilityReference(brighter, pts, homs, 5, 2, 19, 0.5);
  for (size_t k = 0; k < pts.size(); ++k) EXPECT_NEAR(ref_a.lambda[k], ref_b.lambda[k], 1e-9);

  host::StabilityLaunchConfig config;
  config.debug = true;
  host::StabilityLauncher launcher(test::TestRuntime(), geo, config);
  std::vector<host::StabilityKeypoint> keys;
  keys.reserve(pts.size());
  for (const auto& p : pts) keys.push_back({0, p.x, p.y});
  const auto a = launcher.Run({img}, keys, tables);
  const auto b = launcher.Run({brighter}, keys, tables);
  int flips = 0;
  std::vector<bool> flipped(pts.size(), false);
  for (size_t pair = 0; pair < a.argmax.size(); ++pair) {
    if (a.argmax[pair] == b.argmax[pair]) continue;
    const double* sc = &ref_a.central_scores[pair * 25];
    const double max_abs = *std::max_element(sc, sc + 25);
    EXPECT_LE(std::abs(sc[a.argmax[pair]] - sc[b.argmax[pair]]), 1e-5 * max_abs + 1e-10)
        << "pair " << pair << ": the constant changed a clear argmax";
    ++flips;
    flipped[pair / homs.size()] = true;
  }
  std::printf("[ ties     ] %d near-tie argmax flips in %zu pairs\n", flips, a.argmax.size());
  for (size_t k = 0; k < pts.size(); ++k) {
    if (flipped[k]) continue;
    EXPECT_NEAR(a.lambda[k], b.lambda[k], 1e-6 * a.lambda[k] + 1e-7) << pts[k];
    EXPECT_EQ(a.repeatability[k], b.repeatability[k]) << pts[k];
  }
}

}  // namespace
}  // namespace ness
