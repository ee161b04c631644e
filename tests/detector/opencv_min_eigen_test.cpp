// SPDX-License-Identifier: MIT
// The Shi-Tomasi map against OpenCV, a second independent reference.
// (1) Exact: OpenCV filters composed as docs/algorithm.md section 2 defines S: filter2D with Dx /
// Dy (= Sobel / 2)
//     and with the normalised 3x3 Gaussian window (covariance 2), BORDER_CONSTANT (zero padding),
//     then the closed-form smallest eigenvalue. Relative L2 <= 1e-5.
// (2) cv::cornerMinEigenVal(grey float, blockSize 3, ksize 3) differs from S in three stated
//     ways: derivatives Sobel / 12 (= Dx / 6, so the tensor is 1/36 of ours), a 3x3 BOX SUM
//     window (9 x the mean, so 9/36 = 1/4 overall) instead of the Gaussian mean, and
//     BORDER_REFLECT_101 instead of zero padding. So S ~= 4 cornerMinEigenVal away from the
//     edges, exactly where the products are locally constant and approximately elsewhere.
//     On building.jpg (interior, 2 px from the edges) the least-squares factor between them is
//     measured at 3.78 (sharp) / 3.71 (blurred): below 4 because the box spreads weight wider and
//     lambda_min is concave in the tensor, so wider averaging raises OpenCV's value; and the
//     relative L2 difference of S vs 4 x cornerMinEigenVal at 6.5 % (sharp) / 7.5 % (blurred, sigma
//     3; lambda_min cancels more there): asserted < 12 %.
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "host/launch/shi_tomasi.hpp"
#include "tests/detector/detector_test_util.hpp"
#include "tests/test_util.hpp"

namespace ness {
namespace {

cv::Mat DeviceScore(const cv::Mat& grey_float) {
  host::ShiTomasiPipeline p(test::DetectorRuntime(), host::ShiTomasiConfig{});
  p.ComputeMaps(grey_float);
  return p.ScoreToHost();
}

double RelL2(const cv::Mat& a, const cv::Mat& b) { return cv::norm(a, b) / cv::norm(b); }

TEST(ShiTomasiVsOpenCv, ComposedOpenCvFiltersMatchExactly) {
  auto rng = test::TestRng();
  for (auto s : {cv::Size(1, 1), cv::Size(7, 5), cv::Size(131, 77)}) {
    const cv::Mat g = test::RandomImage(s.width, s.height, CV_32FC1, rng);
    const cv::Mat dx = (cv::Mat_<float>(3, 3) << -0.5, 0, 0.5, -1, 0, 1, -0.5, 0, 0.5);
    cv::Mat ix, iy;
    cv::filter2D(g, ix, CV_32F, dx, {-1, -1}, 0, cv::BORDER_CONSTANT);
    cv::filter2D(g, iy, CV_32F, dx.t(), {-1, -1}, 0, cv::BORDER_CONSTANT);
    cv::Mat w = cv::getGaussianKernel(3, std::sqrt(2.0), CV_32F);
    w = w * w.t();
    cv::Mat a, b, c;
    cv::filter2D(ix.mul(ix), a, CV_32F, w, {-1, -1}, 0, cv::BORDER_CONSTANT);
    cv::filter2D(ix.mul(iy), b, CV_32F, w, {-1, -1}, 0, cv::BORDER_CONSTANT);
    cv::Mat cc;
    cv::filter2D(iy.mul(iy), c, CV_32F, w, {-1, -1}, 0, cv::BORDER_CONSTANT);
    cv::Mat disc, root;
    cv::Mat amc = a - c;
    disc = amc.mul(amc) + 4 * b.mul(b);
    cv::sqrt(disc, root);
    const cv::Mat ref = 0.5 * (a + c - root);
    const cv::Mat dev = DeviceScore(g);
    const double scale = cv::norm(ref, cv::NORM_INF);
    EXPECT_LE(cv::norm(dev, ref, cv::NORM_INF), 1e-5 * scale + 1e-9) << s;
  }
}

TEST(ShiTomasiVsOpenCv, CornerMinEigenValTimesFourOnRealContent) {
  cv::Mat colour = cv::imread(test::SourceDir() + "/data/images/building.jpg", cv::IMREAD_COLOR);
  ASSERT_FALSE(colour.empty());
  cv::Mat grey, smooth;
  cv::cvtColor(colour, grey, cv::COLOR_BGR2GRAY);
  grey.convertTo(grey, CV_32F, 1.0 / 255.0);
  cv::GaussianBlur(grey, smooth, cv::Size(), 3.0);
  for (const cv::Mat& g : {grey, smooth}) {
    cv::Mat cv_min;
    cv::cornerMinEigenVal(g, cv_min, 3, 3);
    const cv::Mat dev = DeviceScore(g);
    const cv::Rect inner(2, 2, dev.cols - 4, dev.rows - 4);
    const double alpha = dev(inner).dot(cv_min(inner)) / cv_min(inner).dot(cv_min(inner));
    const double rel = RelL2(dev(inner), 4.0 * cv_min(inner));
    std::printf(
        "least-squares factor %.4f, relative L2 of S vs 4 cornerMinEigenVal %.4f\n", alpha, rel);
    EXPECT_TRUE(alpha > 3.5 && alpha < 4.05) << alpha;
    EXPECT_LT(rel, 0.12);
    EXPECT_GT(RelL2(dev(inner), cv_min(inner)), 0.5);  // the factor 4 is needed
  }
}

}  // namespace
}  // namespace ness
