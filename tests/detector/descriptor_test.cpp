// SPDX-License-Identifier: MIT
// Descriptors at keypoints (ness/descriptor.hpp) against cv::SIFT::compute called directly, and
// the RootSIFT definition (L1-normalise, square root).
#include "ness/descriptor.hpp"

#include <gtest/gtest.h>

#include <opencv2/features2d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "ness/error.hpp"
#include "ness/eval/eval_features.hpp"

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

namespace ness {
namespace {

// DescribeAtPoints (the shared implementation) against OpenCV called directly: ORB and BRISK
// bits unpacked, points near the border dropped with their indices reported.
TEST(Descriptors, DescribeAtPointsBinaryMatchesOpenCv) {
  const cv::Mat image = Building();
  ASSERT_FALSE(image.empty());
  cv::Mat grey;
  cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  std::vector<cv::Point2f> points = {{3.f, 3.f}};  // too close to the border for ORB / BRISK
  for (const auto& k : SomeKeypoints()) points.push_back(ToOpenCvPoint(k));
  for (const std::string name : {"orb", "brisk"}) {
    const auto d = DescribeAtPoints(image, points, name, 12.0f);
    EXPECT_EQ(d.descriptors.cols, DescriptorWidth(name));
    ASSERT_EQ(d.descriptors.rows, static_cast<int>(d.kept.size()));
    ASSERT_FALSE(d.kept.empty());
    EXPECT_NE(d.kept.front(), 0) << name << " kept the border point";
    std::vector<cv::KeyPoint> kps;
    for (size_t i = 0; i < points.size(); ++i) kps.emplace_back(points[i], 12.f, 0.f, 0.f, 0, i);
    cv::Mat raw;
    if (name == "orb")
      cv::ORB::create()->compute(grey, kps, raw);
    else
      cv::BRISK::create()->compute(grey, kps, raw);
    ASSERT_EQ(raw.rows, d.descriptors.rows);
    for (int r = 0; r < raw.rows; ++r) {
      EXPECT_EQ(kps[r].class_id, d.kept[r]);
      for (int c = 0; c < raw.cols * 8; ++c)
        ASSERT_EQ(d.descriptors.at<float>(r, c), (raw.at<uint8_t>(r, c / 8) >> (c % 8)) & 1)
            << name << " row " << r << " bit " << c;
    }
  }
  EXPECT_THROW(DescribeAtPoints(image, points, "surf", 12.0f), InvalidArgument);
  EXPECT_THROW(DescribeAtPoints(image, points, "sift", 0.0f), InvalidArgument);
  EXPECT_EQ(DescribeAtPoints(image, {}, "brisk", 12.0f).descriptors.cols, 512);
}

// ComputeDescriptors is DescribeAtPoints on the keypoints' OpenCV points.
TEST(Descriptors, ComputeDescriptorsIsDescribeAtPoints) {
  const cv::Mat image = Building();
  const auto kps = SomeKeypoints();
  std::vector<cv::Point2f> points;
  for (const auto& k : kps) points.push_back(ToOpenCvPoint(k));
  for (const auto kind : {DescriptorKind::kSift, DescriptorKind::kRootSift}) {
    DescriptorOptions o;
    o.kind = kind;
    const cv::Mat a = ComputeDescriptors(image, kps, o);
    const auto b = DescribeAtPoints(image, points, ToString(kind), o.keypoint_size);
    ASSERT_EQ(b.kept.size(), kps.size());
    EXPECT_EQ(cv::norm(a, b.descriptors, cv::NORM_INF), 0.0);
  }
}

}  // namespace
}  // namespace ness

namespace ness {
namespace {

// Evaluation's DescribePoints goes through the same implementation and filters the scores with
// the points.
TEST(Descriptors, EvalDescribePointsUsesTheSharedImplementation) {
  cv::Mat grey;
  cv::cvtColor(Building(), grey, cv::COLOR_BGR2GRAY);
  std::vector<cv::Point2f> points = {{2.f, 2.f}, {100.f, 120.f}, {300.5f, 200.25f}};
  const auto ref = DescribeAtPoints(grey, points, "orb", 12.0f);
  std::vector<float> scores = {1.f, 2.f, 3.f};
  const cv::Mat d = DescribePoints(grey, "orb", 12.0f, &points, &scores);
  ASSERT_EQ(points.size(), 2u);
  EXPECT_EQ(scores, (std::vector<float>{2.f, 3.f}));
  EXPECT_EQ(cv::norm(d, ref.descriptors, cv::NORM_INF), 0.0);
  EXPECT_THROW(DescribePoints(grey, "none", 12.0f, &points, &scores), InvalidArgument);
}

}  // namespace
}  // namespace ness
