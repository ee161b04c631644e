// SPDX-License-Identifier: MIT
// Features for evaluation: keypoints from one of the compared detectors (ours through
// ness::Detector, or OpenCV's SIFT/ORB/AKAZE/Shi-Tomasi), all described by ONE fixed descriptor
// (RootSIFT by default, upright, at a fixed support size), so that detectors are compared and
// not descriptors. Every detector keeps its k strongest responses: OpenCV's run with their
// detection thresholds at the floor (contrast, Hessian, FAST and quality thresholds), so that a
// low-contrast image still gives k keypoints wherever it has k local maxima, one per location.
// Not thread-safe: use one FeatureExtractor per thread.
#pragma once

#include <map>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "ness/device.hpp"

namespace ness {

// The settings a detector runs with beyond the fields of FeatureOptions (thresholds, window
// sizes, the selection rule), as numbers and as text, keyed by name: written to the evaluation
// results and part of the feature-cache signature.
struct DetectorSettings {
  std::map<std::string, double> numeric;
  std::map<std::string, std::string> text;
};

struct FeatureOptions {
  // Ours (ness::Detector): "shi-tomasi", "harris", "doh", "log", "ss-st", "rs-st", "ness-st".
  // OpenCV: "sift" (DoG), "orb", "akaze", "cv-shi-tomasi" (cv::goodFeaturesToTrack).
  std::string detector = "shi-tomasi";
  int num_keypoints = 2048;  // top-k by detector score, >= 1
  // "rootsift" (SIFT, L1-normalised, element-wise sqrt), "sift", "orb", "brisk". Binary
  // descriptors are unpacked to 0/1 floats, so that squared L2 equals the Hamming distance.
  std::string descriptor = "rootsift";
  // Support size given to the descriptor for every keypoint (cv::KeyPoint::size, pixels);
  // orientation is fixed to 0 (upright). In (0, kMaxDescriptorKeypointSize = 1024].
  float patch_size = 12.0f;
  std::string model;  // NeSS-ST model file (required for ness-st)
  // Ours only: candidates need a base score S > score_threshold (DetectorOptions; the authors'
  // test-time value is 0). Finite, >= 0.
  float score_threshold = 0.0f;
  // Ours only: the sub-pixel step, "newton" (DetectorOptions' default: the scale-free Hessian
  // gate), "newton-authors" (the authors' absolute gate det H > 1e-3), "tensor" (kTensor) or
  // "none" (keypoints at pixel centres).
  std::string subpixel = "newton";
  // SS-ST / RS-ST only: candidates with S above this are ranked first, the others fill up to k
  // (DetectorOptions::stability_saliency_threshold; the authors' test-time 0.003). Finite, >= 0.
  float stability_saliency_threshold = 0.003f;
  // NeSS-ST only: DetectorOptions::ness_saliency_threshold (0 = the authors' ranking).
  float ness_saliency_threshold = 0.0f;
  DeviceOptions device;

  bool Check(std::string* error) const;
  // The effective settings of `detector` (its name must be valid), e.g. for "sift"
  // sift_contrast_threshold, sift_edge_threshold, ... and text "selection".
  DetectorSettings EffectiveSettings() const;
};

// Every detector / descriptor name FeatureOptions accepts.
std::vector<std::string> EvalDetectorNames();
std::vector<std::string> EvalDescriptorNames();
// True when `name` is implemented in this build (ours need the ness::Detector implementation).
bool EvalDetectorAvailable(const std::string& name);

struct Features {
  int width = 0;  // of the image, pixels
  int height = 0;
  // Keypoints in OpenCV's convention (pixel centres at integer coordinates), strongest first
  // (ours: in the Detection's order, so SS-ST / RS-ST put their salient group first).
  std::vector<cv::Point2f> points;
  std::vector<float> scores;
  cv::Mat descriptors;  // CV_32F, one row per point
};

class FeatureExtractor {
 public:
  // Throws InvalidArgument for unknown names or invalid options, and for our detectors when
  // this build lacks them; DeviceError/BuildError on device trouble.
  static std::unique_ptr<FeatureExtractor> Create(const FeatureOptions& options);
  virtual ~FeatureExtractor() = default;
  // image: 8-bit, 1 or 3 (BGR) channels. Returns at most num_keypoints features (fewer when a
  // descriptor drops points too close to the border, e.g. ORB/BRISK).
  virtual Features Extract(const cv::Mat& image) = 0;
  virtual const FeatureOptions& options() const = 0;
};

// Describes given keypoints (OpenCV convention) with the named descriptor: the shared step used
// by every detector. Points the descriptor cannot describe are removed from *points (and from
// *scores when non-null).
cv::Mat DescribePoints(const cv::Mat& gray,
                       const std::string& descriptor,
                       float patch_size,
                       std::vector<cv::Point2f>* points,
                       std::vector<float>* scores);

}  // namespace ness
