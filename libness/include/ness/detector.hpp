// SPDX-License-Identifier: MIT
// Keypoint detectors: the Shi-Tomasi family on the device (spec sections 2-4), SS-ST / RS-ST
// (section 5) and NeSS-ST (section 3 with the U-Net of section 6) as they land.
// Create a Detector from validated DetectorOptions; it keeps its device, programs and buffers
// between calls, so reuse one for many images. A Detector is not thread-safe.
//
// Base score maps S (grey g in [0, 1], Dx = [[-.5,0,.5],[-1,0,1],[-.5,0,.5]], Dy = Dx^T, every
// filter a cross-correlation with zero padding; A, B, C = 3x3 Gaussian window, covariance 2,
// normalised, of Ix^2, IxIy, Iy^2, with products 0 outside the image):
//   shi-tomasi  smallest eigenvalue (A + C - sqrt((A - C)^2 + 4 B^2)) / 2 (spec section 2).
//   harris      (A C - B^2) - harris_k (A + C)^2, harris_k = 0.04 by default.
//   doh         Ixx Iyy - Ixy^2 with Ixx = Dx*Ix, Iyy = Dy*Iy, Ixy = Dy*Ix (Ix, Iy 0 outside the
//               image): the determinant of the Hessian; blobs are its positive maxima.
//   log         |Ixx + Iyy|, the magnitude of the Laplacian (dark and bright blobs alike).
// Selection (spec section 3): a pixel is a candidate when it is the first maximum in raster order
// of its nms_size x nms_size window (outside the image counts as -infinity), S > score_threshold
// and it is at least `border` pixels from every edge; the best k candidates by S, ties by raster
// order (row, then column). Any image size; no padding or cropping is visible in the results.
#pragma once

#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "ness/device.hpp"
#include "ness/keypoint.hpp"
#include "ness/stability.hpp"

namespace ness {

enum class DetectorKind { kShiTomasi, kHarris, kDoH, kLoG, kSsSt, kRsSt, kNessSt };

// What the sub-pixel step does with a Newton offset whose |dx| or |dy| exceeds 0.5 pixel (the
// quadratic model failed; the authors keep such offsets unbounded).
enum class SubpixelOutlier {
  kKeep,     // use the offset as it is (the authors' behaviour)
  kClamp,    // clamp each component to [-0.5, 0.5]
  kDiscard,  // drop the offset: the keypoint stays at its pixel centre
};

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
  // Measured on building.jpg shifted by known sub-pixel amounts (tests/detector/subpixel_test):
  // median errors clamp 0.18-0.36 px = keep, discard 0.19-0.37 px; clamp is kept (bounded).
  SubpixelOutlier subpixel_outlier = SubpixelOutlier::kClamp;
  // The Newton step is taken only where det H > subpixel_min_det (H: the Hessian of S by
  // central differences). Spec section 4 / authors: 1e-3 for S of [0, 1] images. That bound is
  // absolute: on smooth content S is small and almost nothing is refined; 0 refines every
  // maximum with det H > 1e-8 (see tests/detector/subpixel_test.cpp for measurements).
  float subpixel_min_det = 1e-3f;
  // Harris' k in det - k tr^2 (kHarris only). Harris and Stephens / OpenCV: 0.04.
  float harris_k = 0.04f;
  // SS-ST / RS-ST only (spec section 5): the stability score settings (m, d, patch, seed).
  // Candidates are the NMS survivors with S > max(score_threshold, stability.shi_threshold);
  // SS-ST keeps the k smallest lambda (ties: larger S, then raster order), RS-ST the k largest
  // RS (ties: smaller lambda, larger S, raster order). One set of m homographies is drawn from
  // stability.seed when the detector is created and used for every image, so Detect results do
  // not depend on the order images are processed in.
  StabilityOptions stability;
  // kNessSt only: the U-Net weights (safetensors, ness/ness_model.hpp). Required for ness-st.
  std::string model_path;
  DeviceOptions device;

  // Returns false and fills *error ("Invalid DetectorOptions::nms_size = 4. Violated
  // constraint: nms_size is odd and >= 1") when an option is invalid. Constraints:
  // num_keypoints >= 1; nms_size odd in [1, 31]; border >= 0; score_threshold finite;
  // harris_k finite; device.Check.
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

// Milliseconds spent in the last Detect call, by stage (device times from profiling events).
struct DetectTimings {
  double upload_ms = 0;     // host wall time of the (blocking) upload and kernel enqueues
  double grey_ms = 0;       // detector_grey kernel
  double score_ms = 0;      // detector_score kernel
  double nms_ms = 0;        // detector_nms kernel (NMS + sub-pixel of every candidate)
  double select_ms = 0;     // host wall time of the top-k selection
  double total_ms = 0;      // host wall time of the whole Detect call
  double stability_ms = 0;  // SS-ST / RS-ST: host wall time of the stability scoring
  int num_candidates = 0;   // NMS survivors before top-k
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
  // Stage timings of the last Detect (zeros where a detector does not measure them).
  virtual DetectTimings last_timings() const { return {}; }
};

}  // namespace ness
