// SPDX-License-Identifier: MIT
// The public Detector (ness/detector.hpp): options, errors, keypoint contract on the bundled
// image and on edge sizes, agreement with the naive reference pipeline end to end.
#include "ness/detector.hpp"

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include "ness/error.hpp"

#include "tests/detector/detector_test_util.hpp"
#include "tests/test_util.hpp"

namespace ness {
namespace {

cv::Mat Building() {
  cv::Mat m = cv::imread(test::SourceDir() + "/data/images/building.jpg", cv::IMREAD_COLOR);
  if (m.empty()) throw IoError("cannot read data/images/building.jpg");
  return m;
}

TEST(DetectorKindNames, RoundTripAndRejectUnknown) {
  for (auto kind : {DetectorKind::kShiTomasi,
                    DetectorKind::kHarris,
                    DetectorKind::kDoH,
                    DetectorKind::kLoG,
                    DetectorKind::kSsSt,
                    DetectorKind::kRsSt,
                    DetectorKind::kNessSt})
    EXPECT_EQ(ParseDetectorKind(ToString(kind)), kind);
  EXPECT_EQ(ToString(DetectorKind::kShiTomasi), "shi-tomasi");
  try {
    ParseDetectorKind("sift");
    FAIL() << "no exception";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("shi-tomasi"), std::string::npos);
  }
}

TEST(DetectorOptionsCheck, RejectsInvalidValues) {
  std::string error;
  EXPECT_TRUE(DetectorOptions{}.Check(&error)) << error;
  DetectorOptions o;
  o.nms_size = 4;
  EXPECT_FALSE(o.Check(&error));
  EXPECT_EQ(error,
            "Invalid DetectorOptions::nms_size = 4. Violated constraint: nms_size is odd and in "
            "[1, 31]");
  o = {};
  o.num_keypoints = 0;
  EXPECT_FALSE(o.Check(&error));
  o = {};
  o.border = -1;
  EXPECT_FALSE(o.Check(&error));
  o = {};
  o.score_threshold = std::numeric_limits<float>::quiet_NaN();
  EXPECT_FALSE(o.Check(&error));
  EXPECT_THROW(Detector::Create(o), InvalidArgument);
}

TEST(DetectorCreate, NessStNeedsAModel) {
  // Every kind is built in now (ss-st / rs-st: tests/stability, ness-st:
  // tests/libness/ness_model_test.cpp); ness-st without model_path is rejected by Check.
  DetectorOptions o;
  o.kind = DetectorKind::kNessSt;
  std::string error;
  EXPECT_FALSE(o.Check(&error));
  EXPECT_NE(error.find("model_path"), std::string::npos) << error;
  EXPECT_THROW(Detector::Create(o), InvalidArgument);
}

TEST(Detector, RejectsBadImages) {
  auto det = Detector::Create({});
  EXPECT_THROW(det->Detect(cv::Mat()), InvalidArgument);
  EXPECT_THROW(det->Detect(cv::Mat(10, 10, CV_8UC2, cv::Scalar(0))), InvalidArgument);
  EXPECT_THROW(det->Detect(cv::Mat(10, 10, CV_64FC1, cv::Scalar(0))), InvalidArgument);
  EXPECT_THROW(det->Detect(cv::Mat(10, 10, CV_8SC1, cv::Scalar(0))), InvalidArgument);
}

// End to end against the naive reference chain (grey -> S -> NMS -> top-k -> Newton step).
TEST(Detector, MatchesReferencePipelineOnBuilding) {
  const cv::Mat image = Building();
  DetectorOptions o;
  o.num_keypoints = 500;
  o.subpixel_outlier = SubpixelOutlier::kKeep;
  auto det = Detector::Create(o);
  DetectOptions keep;
  keep.keep_maps = true;
  const Detection d = det->Detect(image, keep);
  EXPECT_EQ(d.width, image.cols);
  EXPECT_EQ(d.height, image.rows);
  ASSERT_EQ(d.keypoints.size(), 500u);
  const auto ref_score = reference::Score(reference::Grey(image), DetectorKind::kShiTomasi);
  const auto diff = test::Compare(d.score_map, ref_score);
  EXPECT_LE(diff.rel_l2, 1e-5);
  // Selection on the returned map (fp32) must be exact.
  const auto map = reference::FromMat(d.score_map);
  const auto ref = reference::TopK(reference::Nms(map, 2, 2, 0.0), 500);
  for (size_t i = 0; i < ref.size(); ++i) {
    const auto& k = d.keypoints[i];
    const auto off = reference::SubpixelOffset(map, ref[i].x, ref[i].y);
    EXPECT_NEAR(k.x, ref[i].x + 0.5 + off.x, 1e-3) << i;
    EXPECT_NEAR(k.y, ref[i].y + 0.5 + off.y, 1e-3) << i;
    EXPECT_EQ(k.score, static_cast<float>(ref[i].score));
    EXPECT_EQ(k.base_score, k.score);
    if (i > 0) {
      EXPECT_GE(d.keypoints[i - 1].score, k.score);
    }
  }
}

TEST(Detector, KeypointContractOnEveryKindAndEdgeSizes) {
  auto rng = test::TestRng();
  for (auto kind :
       {DetectorKind::kShiTomasi, DetectorKind::kHarris, DetectorKind::kDoH, DetectorKind::kLoG}) {
    DetectorOptions o;
    o.kind = kind;
    o.num_keypoints = 64;
    auto det = Detector::Create(o);
    for (auto s : {cv::Size(1, 1),
                   cv::Size(2, 2),
                   cv::Size(5, 5),
                   cv::Size(31, 17),
                   cv::Size(1, 4000),
                   cv::Size(4000, 1),
                   cv::Size(130, 97)}) {
      const cv::Mat image = test::RandomImage(s.width, s.height, CV_8UC3, rng);
      const Detection d = det->Detect(image);
      EXPECT_LE(d.keypoints.size(), 64u);
      if (s.width > 40 && s.height > 40) {
        EXPECT_EQ(d.keypoints.size(), 64u) << ToString(kind);
      }
      if (s.width <= 4 || s.height <= 4) {
        EXPECT_TRUE(d.keypoints.empty());  // nothing is 2 px away from every edge
      }
      for (const auto& k : d.keypoints) {
        EXPECT_GT(k.score, 0.0f);
        EXPECT_TRUE(k.x >= 2 && k.y >= 2 && k.x <= s.width - 2 && k.y <= s.height - 2)
            << k.x << "," << k.y;
      }
    }
  }
}

TEST(Detector, BatchEqualsSingleAndIsDeterministic) {
  auto rng = test::TestRng();
  std::vector<cv::Mat> images = {test::RandomImage(64, 48, CV_8UC3, rng),
                                 test::RandomImage(33, 65, CV_16UC1, rng),
                                 test::RandomImage(64, 48, CV_32FC4, rng)};
  DetectorOptions o;
  o.num_keypoints = 40;
  auto det = Detector::Create(o);
  const auto batch = det->DetectBatch(images);
  ASSERT_EQ(batch.size(), 3u);
  for (size_t i = 0; i < images.size(); ++i) {
    const auto single = det->Detect(images[i]);
    ASSERT_EQ(single.keypoints.size(), batch[i].keypoints.size());
    for (size_t j = 0; j < single.keypoints.size(); ++j) {
      EXPECT_EQ(single.keypoints[j].x, batch[i].keypoints[j].x);
      EXPECT_EQ(single.keypoints[j].y, batch[i].keypoints[j].y);
    }
  }
}

}  // namespace
}  // namespace ness
