// SPDX-License-Identifier: MIT
// Keypoint detectors: the Shi-Tomasi family on the device (spec sections 2-4), SS-ST / RS-ST
// (section 5) and NeSS-ST (section 3 with the U-Net of section 6) as they land.
// Create a Detector from validated DetectorOptions; it keeps its device, programs and buffers
// between calls, so reuse one for many images. A Detector is not thread-safe.
#pragma once

#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "ness/device.hpp"
#include "ness/keypoint.hpp"

namespace ness {

enum class DetectorKind { kShiTomasi, kHarris, kDoH, kLoG, kSsSt, kRsSt, kNessSt };

// "shi-tomasi", "harris", "doh", "log", "ss-st", "rs-st", "ness-st".
std::string ToString(DetectorKind kind);
// Inverse of ToString; throws InvalidArgument listing the valid names.
DetectorKind ParseDetectorKind(const std::string& name);

struct DetectorOptions {
  DetectorKind kind = DetectorKind::kShiTomasi;
  // k: the number of keypoints returned, exactly k when that many candidates exist, fewer
  // otherwise (never padded). Paper: 2048.
  int num_keypoints = 2048;
  // Non-maximum suppression window (odd, pixels). Paper/authors: 5.
  int nms_size = 5;
  // A candidate's base score must be strictly greater than this. Authors: 0 at test time.
  float score_threshold = 0.0f;
  // Candidates closer than this many pixels to an edge are never selected. Authors: 2.
  int border = 2;
  // Sub-pixel Newton step on the base score (spec section 4).
  bool subpixel = true;
  DeviceOptions device;

  // Returns false and fills *error ("Invalid DetectorOptions::nms_size = 4. Violated
  // constraint: nms_size is odd and >= 1") when an option is invalid.
  bool Check(std::string* error) const;
};

struct Detection {
  int width = 0;  // of the input image, pixels
  int height = 0;
  std::vector<Keypoint> keypoints;  // sorted by score, descending (ties: raster order)
  // The dense base score map (CV_32FC1, height x width) when DetectOptions::keep_maps is set.
  cv::Mat score_map;
};

struct DetectOptions {
  bool keep_maps = false;
};

class Detector {
 public:
  // Throws InvalidArgument when options.Check fails, DeviceError/BuildError on device trouble.
  static std::unique_ptr<Detector> Create(const DetectorOptions& options);
  virtual ~Detector() = default;

  // image: CV_8U, CV_16U (full range) or CV_32F (in [0, 1]) with 1, 3 (BGR, as cv::imread
  // returns) or 4 (BGRA) channels, any size >= 1 x 1. Throws InvalidArgument otherwise.
  virtual Detection Detect(const cv::Mat& image, const DetectOptions& options = {}) = 0;
  // The same for several images (may overlap transfers and compute).
  virtual std::vector<Detection> DetectBatch(const std::vector<cv::Mat>& images,
                                             const DetectOptions& options = {});

  virtual const DetectorOptions& options() const = 0;
  virtual const DeviceInfo& device() const = 0;
};

}  // namespace ness
