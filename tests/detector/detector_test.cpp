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
  o.subpixel_method = SubpixelMethod::kNewton;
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

// The kTensor sub-pixel method against the brute-force double reference (a dense
// 0.01 px grid; the library searches coarse to fine, so on a flat or multi-modal top it may stop
// at another point: at least 90 % agree within 0.015 px, every point is within 0.2 % of the
// reference maximum, and all stay in the pixel).
TEST(Detector, TensorSubpixelMatchesReferenceOnBuilding) {
  const cv::Mat image = Building();
  for (const DetectorKind kind : {DetectorKind::kShiTomasi, DetectorKind::kHarris}) {
    DetectorOptions o;
    o.kind = kind;
    o.num_keypoints = 60;
    o.subpixel_method = SubpixelMethod::kTensor;
    const auto kps = Detector::Create(o)->Detect(image).keypoints;
    o.subpixel = false;  // the integer pixels (an offset of +-0.5 makes floor ambiguous)
    const auto pixels = Detector::Create(o)->Detect(image).keypoints;
    ASSERT_EQ(kps.size(), 60u);
    ASSERT_EQ(pixels.size(), 60u);
    const auto grey = reference::Grey(image);
    size_t agree = 0;
    for (size_t i = 0; i < kps.size(); ++i) {
      const auto& k = kps[i];
      const int x = static_cast<int>(pixels[i].x), y = static_cast<int>(pixels[i].y);
      const auto off = reference::TensorSubpixelOffset(
          grey, x, y, kind == DetectorKind::kHarris ? o.harris_k : -1.0);
      const bool ok =
          std::abs(k.x - (x + 0.5 + off.x)) <= 0.015 && std::abs(k.y - (y + 0.5 + off.y)) <= 0.015;
      // Wherever it stops, the library's point is a maximum of the reference surface up to
      // the fine grid step.
      const double h = kind == DetectorKind::kHarris ? o.harris_k : -1.0;
      const double ref_max = reference::TensorScoreAt(grey, x, y, off.x, off.y, h);
      const double at_lib = reference::TensorScoreAt(grey, x, y, k.x - x - 0.5, k.y - y - 0.5, h);
      EXPECT_GE(at_lib, ref_max - 2e-3 * std::abs(ref_max)) << x << " " << y;
      agree += ok;
      EXPECT_LE(std::abs(k.x - (x + 0.5)), 0.5f + 1e-6f);
      EXPECT_LE(std::abs(k.y - (y + 0.5)), 0.5f + 1e-6f);
    }
    EXPECT_GE(agree, 54u) << ToString(kind);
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

namespace ness {
namespace {

// Images too large for the device are refused with a message naming the image size and the
// limit (an artificial limit here); images that fit still work on the same detector.
TEST(Detector, RefusesImagesTooLargeForTheDevice) {
  DetectorOptions o;
  o.device_memory_limit_bytes = 4 << 20;  // 4 MiB
  auto det = Detector::Create(o);
  // 640 x 480 x 3 bytes + padded grey and score maps (~1.3 MB each) fit in 4 MiB ...
  EXPECT_NO_THROW(det->Detect(cv::Mat(480, 640, CV_8UC3, cv::Scalar(7))));
  // ... 1920 x 1080 does not: its float maps alone are 8 MB each.
  try {
    det->Detect(cv::Mat(1080, 1920, CV_8UC3, cv::Scalar(7)));
    ADD_FAILURE() << "no exception";
  } catch (const InvalidArgument& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("1920 x 1080"), std::string::npos) << what;
    EXPECT_NE(what.find("device_memory_limit_bytes = 4194304"), std::string::npos) << what;
  }
  // The detector is still usable after the refusal.
  auto rng = test::TestRng();
  const cv::Mat small = test::RandomImage(97, 61, CV_8UC1, rng);
  DetectorOptions plain;
  EXPECT_EQ(det->Detect(small).keypoints.size(),
            Detector::Create(plain)->Detect(small).keypoints.size());
  // The real device limits are reported and positive.
  EXPECT_GT(det->device().max_alloc_bytes, 0);
  EXPECT_GT(det->device().global_memory_bytes, 0);
  o.device_memory_limit_bytes = -1;
  EXPECT_THROW(Detector::Create(o), InvalidArgument);
}

}  // namespace
}  // namespace ness

namespace ness {
namespace {

// Expects the same keypoints, bit for bit, in the same order; `what` names the case.
void ExpectSameKeypoints(const std::vector<Keypoint>& a,
                         const std::vector<Keypoint>& b,
                         const std::string& what) {
  ASSERT_EQ(a.size(), b.size()) << what;
  for (size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a[i].x, b[i].x) << what << " " << i;
    ASSERT_EQ(a[i].y, b[i].y) << what << " " << i;
    ASSERT_EQ(a[i].score, b[i].score) << what << " " << i;
  }
}

// Device top-k (bitonic network) gives exactly the host's result: random images, building.jpg,
// k below, at and above the candidate count, and an image full of equal scores (ties by raster
// order).
TEST(Detector, DeviceSelectionEqualsHostSelection) {
  auto rng = test::TestRng();
  std::vector<cv::Mat> images = {Building(),
                                 test::RandomImage(203, 117, CV_8UC3, rng),
                                 test::RandomImage(1, 40, CV_8UC1, rng),
                                 test::RandomImage(33, 5, CV_8UC1, rng)};
  cv::Mat ties(64, 96, CV_8UC1, cv::Scalar(0));
  for (int y = 4; y < 64; y += 8)
    for (int x = 4; x < 96; x += 8) ties.at<uint8_t>(y, x) = 255;  // identical isolated dots
  images.push_back(ties);
  for (const int k : {1, 7, 96, 2048, 100000}) {
    DetectorOptions o;
    o.num_keypoints = k;
    auto host_det = Detector::Create(o);
    o.select_on_device = true;
    auto device_det = Detector::Create(o);
    for (const auto& image : images) {
      ExpectSameKeypoints(
          host_det->Detect(image).keypoints,
          device_det->Detect(image).keypoints,
          std::to_string(k) + " " + std::to_string(image.cols) + "x" + std::to_string(image.rows));
      EXPECT_EQ(host_det->last_timings().num_candidates, device_det->last_timings().num_candidates);
    }
  }
}

}  // namespace
}  // namespace ness

namespace ness {
namespace {

// DetectBatch (two queues, overlapped) returns exactly what Detect returns image by image:
// sizes change within the batch (reallocation), types differ, maps kept.
TEST(Detector, BatchEqualsSingle) {
  auto rng = test::TestRng();
  std::vector<cv::Mat> images = {Building(),
                                 test::RandomImage(203, 117, CV_8UC3, rng),
                                 test::RandomImage(203, 117, CV_16UC1, rng),
                                 test::RandomImage(1, 1, CV_8UC1, rng),
                                 Building(),
                                 test::RandomImage(64, 300, CV_32FC4, rng)};
  for (const auto method : {SubpixelMethod::kTensor, SubpixelMethod::kNewton}) {
    DetectorOptions o;
    o.num_keypoints = 300;
    o.subpixel_method = method;
    auto det = Detector::Create(o);
    DetectOptions keep;
    keep.keep_maps = true;
    const auto batch = det->DetectBatch(images, keep);
    ASSERT_EQ(batch.size(), images.size());
    for (size_t i = 0; i < images.size(); ++i) {
      const auto single = det->Detect(images[i], keep);
      EXPECT_EQ(batch[i].width, single.width);
      EXPECT_EQ(batch[i].height, single.height);
      ExpectSameKeypoints(batch[i].keypoints, single.keypoints, std::to_string(i));
      EXPECT_EQ(cv::norm(batch[i].score_map, single.score_map, cv::NORM_INF), 0.0) << i;
    }
  }
}

}  // namespace
}  // namespace ness
