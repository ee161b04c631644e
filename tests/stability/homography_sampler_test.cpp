// SPDX-License-Identifier: MIT
// StabilityOptions validation and the homography sampler of docs/algorithm.md section 5: corner
// bounds, DLT exactness, seed reproducibility.
#include <gtest/gtest.h>

#include <cmath>

#include "ness/error.hpp"
#include "ness/stability.hpp"

#include "tests/test_util.hpp"

namespace ness {
namespace {

cv::Point2d Apply(const Homography& h, const cv::Point2d& p) {
  const cv::Vec3d v = h * cv::Vec3d(p.x, p.y, 1.0);
  return {v[0] / v[2], v[1] / v[2]};
}

TEST(StabilityOptions, DefaultsArePaperValues) {
  StabilityOptions o;
  std::string error;
  EXPECT_TRUE(o.Check(&error)) << error;
  EXPECT_EQ(o.patch_size(), 9);
  EXPECT_EQ(o.scaled_patch_size(), 19);
  EXPECT_EQ(o.num_homographies, 100);
  EXPECT_FLOAT_EQ(o.shi_threshold, 0.005f);
}

TEST(StabilityOptions, RejectsInvalidValues) {
  const auto invalid = [](auto mutate, const std::string& field) {
    StabilityOptions o;
    mutate(o);
    std::string error;
    EXPECT_FALSE(o.Check(&error)) << field;
    EXPECT_NE(error.find("StabilityOptions::" + field), std::string::npos) << error;
  };
  invalid([](StabilityOptions& o) { o.nms_size = 4; }, "nms_size");
  invalid([](StabilityOptions& o) { o.nms_size = 0; }, "nms_size");
  invalid([](StabilityOptions& o) { o.border = 0; }, "border");
  invalid([](StabilityOptions& o) { o.scale_factor = 1.0; }, "scale_factor");
  invalid([](StabilityOptions& o) { o.scale_factor = NAN; }, "scale_factor");
  invalid([](StabilityOptions& o) { o.scale_factor = 1.1; }, "scale_factor");  // ps < p + 2
  invalid([](StabilityOptions& o) { o.num_homographies = 0; }, "num_homographies");
  invalid([](StabilityOptions& o) { o.repeat_epsilon = 0; }, "repeat_epsilon");
  StabilityOptions bad;
  bad.nms_size = 2;
  EXPECT_THROW(HomographySampler{bad}, InvalidArgument);
}

TEST(StabilityOptions, ScaledPatchSizeFollowsFormula) {
  for (double d : {1.414, 1.681, 2.0, 2.378, 2.828}) {
    StabilityOptions o;
    o.scale_factor = d;
    EXPECT_EQ(o.scaled_patch_size(), static_cast<int>(std::floor(9 * d)) / 2 * 2 + 1) << d;
    EXPECT_EQ(o.scaled_patch_size() % 2, 1);
  }
}

TEST(HomographyFromCorners, MapsCornersExactlyAndRejectsDegenerate) {
  const std::vector<cv::Point2d> src = {{0, 0}, {0, 10}, {10, 10}, {10, 0}};
  const std::vector<cv::Point2d> dst = {{1, 2}, {0.5, 9}, {9, 8.5}, {8, 1}};
  const Homography h = HomographyFromCorners(src, dst);
  for (int i = 0; i < 4; ++i) {
    const auto p = Apply(h, src[i]);
    EXPECT_NEAR(p.x, dst[i].x, 1e-10);
    EXPECT_NEAR(p.y, dst[i].y, 1e-10);
  }
  EXPECT_DOUBLE_EQ(h(2, 2), 1.0);
  const std::vector<cv::Point2d> line = {{0, 0}, {1, 1}, {2, 2}, {3, 3}};
  EXPECT_THROW(HomographyFromCorners(src, line), InvalidArgument);
  EXPECT_THROW(HomographyFromCorners({{0, 0}}, dst), InvalidArgument);
}

// Target corners inside the bounds of docs/algorithm.md section 5, and H maps the ps-square's
// corners onto them.
TEST(HomographySampler, CornersWithinSpecBounds) {
  for (double d : {1.5, 2.0, 2.828}) {
    StabilityOptions o;
    o.scale_factor = d;
    o.seed = test::TestSeed();
    const double ps = o.scaled_patch_size();
    const double h = d / 2 + 0.5;
    const double outer = 0.5 - 0.5 / h;
    const double inner = 0.5 / h - 0.5 / (h * h);
    const std::vector<cv::Point2d> src = {{0, 0}, {0, ps}, {ps, ps}, {ps, 0}};
    HomographySampler sampler(o);
    double min_l = 1, max_l = 0, min_q = 1, max_q = -1;
    for (int j = 0; j < 500; ++j) {
      std::vector<cv::Point2d> corners;
      const Homography hom = sampler.SampleOne(&corners);
      ASSERT_EQ(corners.size(), 4u);
      for (int i = 0; i < 4; ++i) {
        const auto p = Apply(hom, src[i]);
        ASSERT_NEAR(p.x, corners[i].x, 1e-9);
        ASSERT_NEAR(p.y, corners[i].y, 1e-9);
      }
      const double l = corners[0].x / ps - outer;  // left edge shift (both left corners)
      const double r = corners[2].x / ps - (1 - outer);
      const double q = corners[0].y / ps - outer;
      EXPECT_NEAR(corners[1].x / ps - outer, l, 1e-12);
      EXPECT_NEAR(corners[3].x / ps - (1 - outer), r, 1e-12);
      EXPECT_NEAR(corners[1].y / ps - (1 - outer), -q, 1e-12);  // c1 gets -q
      EXPECT_NEAR(corners[2].y / ps - (1 - outer), q, 1e-12);   // c2 gets +q
      EXPECT_NEAR(corners[3].y / ps - outer, -q, 1e-12);        // c3 gets -q
      EXPECT_GE(l, 0);
      EXPECT_LT(l, inner);
      EXPECT_LE(r, 0);
      EXPECT_GT(r, -inner);
      EXPECT_GE(q, -inner);
      EXPECT_LT(q, inner);
      min_l = std::min(min_l, l);
      max_l = std::max(max_l, l);
      min_q = std::min(min_q, q);
      max_q = std::max(max_q, q);
    }
    // 500 uniform draws cover most of their ranges.
    EXPECT_LT(min_l, 0.05 * inner);
    EXPECT_GT(max_l, 0.95 * inner);
    EXPECT_LT(min_q, -0.9 * inner);
    EXPECT_GT(max_q, 0.9 * inner);
  }
}

TEST(HomographySampler, SeedReproducibility) {
  StabilityOptions o;
  o.num_homographies = 20;
  o.seed = 42;
  HomographySampler a(o), b(o);
  const auto first = a.Sample();
  const auto again = b.Sample();
  ASSERT_EQ(first.size(), 20u);
  for (size_t j = 0; j < first.size(); ++j)
    for (int i = 0; i < 9; ++i) EXPECT_EQ(first[j].val[i], again[j].val[i]);
  // The next set differs (fresh draws), and another seed differs.
  const auto second = a.Sample();
  EXPECT_NE(first[0].val[0], second[0].val[0]);
  o.seed = 43;
  HomographySampler c(o);
  EXPECT_NE(c.Sample()[0].val[0], first[0].val[0]);
}

}  // namespace
}  // namespace ness
