// SPDX-License-Identifier: MIT
// Descriptors at keypoints (ness/descriptor.hpp) against cv::SIFT::compute called directly, and
// the RootSIFT definition (L1-normalise, square root).
#include "ness/descriptor.hpp"

#include <gtest/gtest.h>

#include <opencv2/features2d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "ness/error.hpp"

#include "tests/test_util.hpp"

namespace ness {
namespace {

cv::Mat Building() {
  return cv::imread(test::SourceDir() + "/data/images/building.jpg", cv::IMREAD_COLOR);
}

std::vector<Keypoint> SomeKeypoints() {
  std::vector<Keypoint> k;
  for (int i = 0; i < 40; ++i) {
    Keypoint p;
    p.x = 30.5f + 19.25f * i;
    p.y = 40.5f + 13.75f * (i % 37);
    k.push_back(p);
  }
  return k;
}

TEST(Descriptors, NamesAndOptions) {
  for (auto kind : {DescriptorKind::kNone, DescriptorKind::kSift, DescriptorKind::kRootSift})
    EXPECT_EQ(ParseDescriptorKind(ToString(kind)), kind);
  EXPECT_THROW(ParseDescriptorKind("orb"), InvalidArgument);
  DescriptorOptions o;
  o.keypoint_size = 0;
  std::string error;
  EXPECT_FALSE(o.Check(&error));
  EXPECT_THROW(ComputeDescriptors(Building(), SomeKeypoints(), o), InvalidArgument);
  EXPECT_EQ(DescriptorSize(DescriptorKind::kSift), 128);
  EXPECT_EQ(DescriptorSize(DescriptorKind::kNone), 0);
}

TEST(Descriptors, SiftMatchesOpenCvAtTheSamePointsInOrder) {
  const cv::Mat image = Building();
  ASSERT_FALSE(image.empty());
  const auto keypoints = SomeKeypoints();
  DescriptorOptions o;
  o.kind = DescriptorKind::kSift;
  const cv::Mat d = ComputeDescriptors(image, keypoints, o);
  ASSERT_EQ(d.rows, 40);
  ASSERT_EQ(d.cols, 128);
  ASSERT_EQ(d.type(), CV_32F);
  cv::Mat grey;
  cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  auto sift = cv::SIFT::create();
  for (int i : {0, 7, 39}) {  // one keypoint at a time: the row order is the input order
    std::vector<cv::KeyPoint> one = {
        cv::KeyPoint(keypoints[i].x - 0.5f, keypoints[i].y - 0.5f, o.keypoint_size, 0.0f)};
    cv::Mat ref;
    sift->compute(grey, one, ref);
    ASSERT_EQ(ref.rows, 1);
    EXPECT_LT(cv::norm(ref.row(0), d.row(i), cv::NORM_INF), 1e-3) << i;
    EXPECT_GT(cv::norm(ref.row(0)), 100.0);
  }
}

TEST(Descriptors, RootSiftIsSqrtOfL1NormalisedSift) {
  const cv::Mat image = Building();
  const auto keypoints = SomeKeypoints();
  DescriptorOptions o;
  o.kind = DescriptorKind::kSift;
  const cv::Mat sift = ComputeDescriptors(image, keypoints, o);
  o.kind = DescriptorKind::kRootSift;
  const cv::Mat root = ComputeDescriptors(image, keypoints, o);
  ASSERT_EQ(root.rows, sift.rows);
  for (int i = 0; i < root.rows; ++i) {
    const double l1 = cv::norm(sift.row(i), cv::NORM_L1);
    EXPECT_NEAR(cv::norm(root.row(i)), 1.0, 1e-5);
    for (int j = 0; j < 128; j += 17)
      EXPECT_NEAR(root.at<float>(i, j), std::sqrt(sift.at<float>(i, j) / l1), 1e-6);
  }
}

TEST(Descriptors, NoneAndEmptyAndOtherImageTypes) {
  DescriptorOptions o;
  o.kind = DescriptorKind::kNone;
  EXPECT_TRUE(ComputeDescriptors(Building(), SomeKeypoints(), o).empty());
  o.kind = DescriptorKind::kSift;
  const cv::Mat empty = ComputeDescriptors(Building(), {}, o);
  EXPECT_EQ(empty.rows, 0);
  cv::Mat f;
  Building().convertTo(f, CV_32F, 1.0 / 255);
  const cv::Mat a = ComputeDescriptors(f, SomeKeypoints(), o);
  const cv::Mat b = ComputeDescriptors(Building(), SomeKeypoints(), o);
  ASSERT_EQ(a.rows, b.rows);
  EXPECT_LT(cv::norm(a, b, cv::NORM_L2) / cv::norm(b), 0.05);  // grey rounding differs slightly
  EXPECT_THROW(ComputeDescriptors(cv::Mat(), SomeKeypoints(), o), InvalidArgument);
}

}  // namespace
}  // namespace ness
