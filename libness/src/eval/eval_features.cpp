// SPDX-License-Identifier: MIT
// FeatureExtractor (ness/eval_features.hpp): our detectors through ness::Detector, OpenCV's
// (sift, orb, akaze, cv-shi-tomasi) by name, then one shared descriptor step at a fixed upright
// support size.
#include "ness/eval_features.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "ness/descriptor.hpp"
#include "ness/detector.hpp"
#include "ness/error.hpp"

namespace ness {
namespace {

const std::vector<std::string> kOurs = {
    "shi-tomasi", "harris", "doh", "log", "ss-st", "rs-st", "ness-st"};
const std::vector<std::string> kOpenCv = {"sift", "orb", "akaze", "cv-shi-tomasi"};
const std::vector<std::string> kDescriptors = {"rootsift", "sift", "orb", "brisk"};

bool Contains(const std::vector<std::string>& v, const std::string& s) {
  return std::find(v.begin(), v.end(), s) != v.end();
}

std::string Join(const std::vector<std::string>& v) {
  std::string out;
  for (const auto& s : v) out += (out.empty() ? "" : ", ") + s;
  return out;
}

cv::Mat ToGray8(const cv::Mat& image) {
  if (image.empty()) throw InvalidArgument("FeatureExtractor: empty image");
  if (image.depth() != CV_8U) throw InvalidArgument("FeatureExtractor: image must be 8-bit");
  cv::Mat gray;
  if (image.channels() == 1) {
    gray = image;
  } else if (image.channels() == 3) {
    cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
  } else if (image.channels() == 4) {
    cv::cvtColor(image, gray, cv::COLOR_BGRA2GRAY);
  } else {
    throw InvalidArgument("FeatureExtractor: image must have 1, 3 or 4 channels");
  }
  return gray;
}

// Strongest first; equal scores in raster order, so the order never depends on the detector's
// internal enumeration.
void SortAndTruncate(std::vector<cv::KeyPoint>* kps, int k) {
  std::stable_sort(kps->begin(), kps->end(), [](const cv::KeyPoint& a, const cv::KeyPoint& b) {
    if (a.response != b.response) return a.response > b.response;
    if (a.pt.y != b.pt.y) return a.pt.y < b.pt.y;
    return a.pt.x < b.pt.x;
  });
  if (static_cast<int>(kps->size()) > k) kps->resize(k);
}

class ExtractorImpl : public FeatureExtractor {
 public:
  explicit ExtractorImpl(const FeatureOptions& options) : options_(options) {
    if (Contains(kOurs, options.detector)) {
      DetectorOptions d;
      d.kind = ParseDetectorKind(options.detector);
      d.num_keypoints = options.num_keypoints;
      d.score_threshold = options.score_threshold;
      // The paper's protocol: the authors' sub-pixel step (spec section 4, the library's
      // default), not kTensor. Measured on graf1 -> graf3 (2048 Shi-Tomasi, RootSIFT at 12 px,
      // mutual NN, matches within 3 px of the true homography): median residual kNewton 0.715 px,
      // kTensor 0.678 px, integer 0.830 px; the RANSAC corner error of tests/eval/graf_test is
      // 1.93 px with kNewton and 3.67 px with kTensor (one RANSAC outcome on ~115 inliers).
      d.subpixel_method =
          options.subpixel == "tensor" ? SubpixelMethod::kTensor : SubpixelMethod::kNewton;
      d.subpixel = options.subpixel != "none";
      d.device = options.device;
      d.model_path = options.model;  // ness-st only; "" fails DetectorOptions::Check
      detector_ = Detector::Create(d);
    }
  }

  Features Extract(const cv::Mat& image) override {
    cv::Mat gray = ToGray8(image);
    Features f;
    f.width = image.cols;
    f.height = image.rows;
    std::vector<cv::KeyPoint> kps;
    if (detector_) {
      Detection det = detector_->Detect(image);
      for (const auto& k : det.keypoints) {
        kps.emplace_back(ToOpenCvPoint(k), options_.patch_size, -1.f, k.score);
      }
    } else {
      kps = DetectOpenCv(gray);
    }
    SortAndTruncate(&kps, options_.num_keypoints);
    for (const auto& k : kps) {
      f.points.push_back(k.pt);
      f.scores.push_back(k.response);
    }
    f.descriptors =
        DescribePoints(gray, options_.descriptor, options_.patch_size, &f.points, &f.scores);
    return f;
  }

  const FeatureOptions& options() const override { return options_; }

 private:
  std::vector<cv::KeyPoint> DetectOpenCv(const cv::Mat& gray) const {
    std::vector<cv::KeyPoint> kps;
    const std::string& name = options_.detector;
    if (name == "sift") {
      cv::SIFT::create()->detect(gray, kps);
    } else if (name == "orb") {
      cv::ORB::create(options_.num_keypoints)->detect(gray, kps);
    } else if (name == "akaze") {
      cv::AKAZE::create()->detect(gray, kps);
    } else if (name == "cv-shi-tomasi") {
      std::vector<cv::Point2f> corners;
      cv::goodFeaturesToTrack(gray, corners, options_.num_keypoints, 1e-4, 2.0, cv::noArray(), 3);
      cv::Mat eig;
      cv::cornerMinEigenVal(gray, eig, 3);
      for (const auto& c : corners) {
        kps.emplace_back(c, 1.f, -1.f, eig.at<float>(cvRound(c.y), cvRound(c.x)));
      }
    }
    // SIFT reports one keypoint per dominant orientation: keep one per location.
    cv::KeyPointsFilter::removeDuplicated(kps);
    return kps;
  }

  FeatureOptions options_;
  std::unique_ptr<Detector> detector_;
};

}  // namespace

bool FeatureOptions::Check(std::string* error) const {
  std::ostringstream msg;
  if (!Contains(kOurs, detector) && !Contains(kOpenCv, detector)) {
    msg << "Invalid FeatureOptions::detector = '" << detector << "'. Valid: " << Join(kOurs) << ", "
        << Join(kOpenCv);
  } else if (!Contains(kDescriptors, descriptor)) {
    msg << "Invalid FeatureOptions::descriptor = '" << descriptor
        << "'. Valid: " << Join(kDescriptors);
  } else if (num_keypoints < 1) {
    msg << "Invalid FeatureOptions::num_keypoints = " << num_keypoints
        << ". Violated constraint: num_keypoints >= 1";
  } else if (!(patch_size > 0)) {
    msg << "Invalid FeatureOptions::patch_size = " << patch_size
        << ". Violated constraint: patch_size > 0";
  } else if (subpixel != "newton" && subpixel != "tensor" && subpixel != "none") {
    msg << "Invalid FeatureOptions::subpixel = '" << subpixel << "'. Valid: newton, tensor, none";
  } else if (!(score_threshold >= 0) || !std::isfinite(score_threshold)) {
    msg << "Invalid FeatureOptions::score_threshold = " << score_threshold
        << ". Violated constraint: finite and >= 0";
  } else {
    std::string device_error;
    if (!device.Check(&device_error)) msg << device_error;
  }
  if (msg.str().empty()) return true;
  if (error) *error = msg.str();
  return false;
}

std::vector<std::string> EvalDetectorNames() {
  std::vector<std::string> out = kOurs;
  out.insert(out.end(), kOpenCv.begin(), kOpenCv.end());
  return out;
}

std::vector<std::string> EvalDescriptorNames() { return kDescriptors; }

bool EvalDetectorAvailable(const std::string& name) {
  return Contains(kOpenCv, name) || Contains(kOurs, name);
}

std::unique_ptr<FeatureExtractor> FeatureExtractor::Create(const FeatureOptions& options) {
  std::string error;
  if (!options.Check(&error)) throw InvalidArgument(error);
  return std::make_unique<ExtractorImpl>(options);
}

cv::Mat DescribePoints(const cv::Mat& gray_in,
                       const std::string& descriptor,
                       float patch_size,
                       std::vector<cv::Point2f>* points,
                       std::vector<float>* scores) {
  if (!Contains(kDescriptors, descriptor))
    throw InvalidArgument("DescribePoints: unknown descriptor '" + descriptor +
                          "'. Valid: " + Join(kDescriptors));
  // The shared implementation (ness/descriptor.hpp).
  PointDescriptors d = DescribeAtPoints(ToGray8(gray_in), *points, descriptor, patch_size);
  if (d.kept.size() != points->size()) {
    std::vector<cv::Point2f> kept_points;
    std::vector<float> kept_scores;
    for (const int i : d.kept) {
      kept_points.push_back((*points)[i]);
      if (scores) kept_scores.push_back((*scores)[i]);
    }
    *points = std::move(kept_points);
    if (scores) *scores = std::move(kept_scores);
  }
  return d.descriptors;
}

}  // namespace ness
