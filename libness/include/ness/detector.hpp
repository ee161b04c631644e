// SPDX-License-Identifier: MIT
// Keypoint detectors: the Shi-Tomasi family on the device (docs/algorithm.md sections 2-4), SS-ST /
// RS-ST (section 5) and NeSS-ST (section 3 with the U-Net of section 6). Create a Detector from
// validated DetectorOptions; it keeps its device, programs and buffers between calls, so reuse one
// for many images. A Detector is not thread-safe.
//
// Base score maps S (grey g in [0, 1], Dx = [[-.5,0,.5],[-1,0,1],[-.5,0,.5]], Dy = Dx^T, every
// filter a cross-correlation with zero padding; A, B, C = 3x3 Gaussian window, covariance 2,
// normalised, of Ix^2, IxIy, Iy^2, with products 0 outside the image):
//   shi-tomasi  smallest eigenvalue (A + C - sqrt((A - C)^2 + 4 B^2)) / 2 (docs/algorithm.md
//   section 2). harris      (A C - B^2) - harris_k (A + C)^2, harris_k = 0.04 by default. doh Ixx
//   Iyy - Ixy^2 with Ixx = Dx*Ix, Iyy = Dy*Iy, Ixy = Dy*Ix (Ix, Iy 0 outside the
//               image): the determinant of the Hessian; blobs are its positive maxima.
//   log         |Ixx + Iyy|, the magnitude of the Laplacian (dark and bright blobs alike).
// Selection (docs/algorithm.md section 3): a pixel is a candidate when it is the first maximum in
// raster order of its nms_size x nms_size window (outside the image counts as -infinity), S >
// score_threshold and it is at least `border` pixels from every edge; the best k candidates by S,
// ties by raster order (row, then column). Any image size; no padding or cropping is visible in the
// results.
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

// How the sub-pixel step locates the maximum (DetectorOptions::subpixel_method).
enum class SubpixelMethod {
  // docs/algorithm.md section 4: one Newton step -H^-1 g on 3 x 3 central differences of S, taken
  // where
  // det H > subpixel_min_det; subpixel_outlier bounds it. Every detector kind.
  kNewton,
  // The maximum over the keypoint's pixel of the score recomputed from the structure tensor
  // A, B, C interpolated with a normalised Lanczos-3 kernel (grid search, 0.01 px step). For
  // shi-tomasi and harris; doh and log use kNewton. The offset is within [-0.5, 0.5] by
  // construction (subpixel_outlier and subpixel_min_det do not apply). Why: min-eig has a
  // kink exactly at corners (where A = C, B = 0), a peak narrower than a pixel that no quadratic
  // through 3 x 3 samples of S can locate; A, B, C are smooth.
  kTensor,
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
  // Sub-pixel Newton step on the base score (docs/algorithm.md section 4).
  bool subpixel = true;
  // kNewton only: what happens to an offset beyond half a pixel. Clamp (the default) and keep
  // agree within 0.002 px on exact sub-pixel shifts, discard is worse (benchmarks/README.md).
  SubpixelOutlier subpixel_outlier = SubpixelOutlier::kClamp;
  // kNewton only: the step is taken at a maximum of the quadratic model (H negative definite, H
  // the Hessian of S by central differences) where det H > subpixel_min_det and
  // det H > subpixel_min_rel_det * S^2. The authors gate with the absolute det H > 1e-3 (set
  // subpixel_min_det = 1e-3, subpixel_min_rel_det = 0 for their step), which ignores the scale of
  // S and refines almost no keypoint; the relative bound is scale-free (docs/algorithm.md
  // section 4, measurements in docs/evaluation.md section 10).
  float subpixel_min_det = 0.0f;
  float subpixel_min_rel_det = 1e-3f;
  // kNewton (the paper's step, computed inside the NMS kernel, ~0 host time) is the default, so
  // that detections follow the paper and SS-ST / NeSS-ST (which always use it) rank the same
  // points. kTensor is about twice as accurate on realistically blurred content (it meets a
  // 0.1 px goal) at a cost in host time spread over up to 4 threads (DetectTimings::
  // subpixel_ms): at 640x480 more than the rest of the detection. Numbers: benchmarks/README.md.
  SubpixelMethod subpixel_method = SubpixelMethod::kNewton;
  // Harris' k in det - k tr^2 (kHarris only). Harris and Stephens / OpenCV: 0.04.
  float harris_k = 0.04f;
  // SS-ST / RS-ST only (docs/algorithm.md section 5): the stability score settings (m, d, patch,
  // seed). Candidates are the NMS survivors with S > score_threshold, in two groups ranked alike:
  // first the salient ones, S > stability_saliency_threshold; then, only when there are fewer than
  // k of those, the others (scored only then), so that k keypoints come back wherever the image has
  // k candidates. Within a group SS-ST ranks by smallest lambda (ties: larger S, then raster
  // order), RS-ST by largest RS (ties: smaller lambda, larger S, raster order).
  // Keypoint::base_score holds S, so a caller can drop the non-salient ones. One set of m
  // homographies is drawn from stability.seed when the detector is created and used for every
  // image, so Detect results do not depend on the order images are processed in.
  StabilityOptions stability;
  // SS-ST / RS-ST only: the saliency threshold on S of the first group above (finite, >= 0).
  // The authors' test-time value 0.003; it is not the training mask t_Shi
  // (StabilityOptions::shi_threshold, 0.005), which SS-ST / RS-ST do not use.
  float stability_saliency_threshold = 0.003f;
  // kNessSt only: candidates with S > ness_saliency_threshold are ranked first (by exp(-NeSS)),
  // then the others in the same order, so k keypoints still come back; 0 (the default, the
  // authors' test-time setting) ranks every candidate alike. A floor against the candidates the
  // training mask (S > t_Shi) never showed the network (docs/algorithm.md section 3). Finite,
  // >= 0.
  float ness_saliency_threshold = 0.0f;
  // kNessSt only: the U-Net weights (safetensors, ness/ness_model.hpp). Required for ness-st.
  std::string model_path;
  // Where the top-k selection runs: false = host (nth_element + sort of the read-back NMS
  // candidates), true = device (bitonic network on the compacted candidates, only k records read
  // back). The results are identical (tests/detector/detector_test). Host is the default: on the
  // PoCL CPU device it is much faster (benchmarks/README.md).
  bool select_on_device = false;
  DeviceOptions device;
  // Images whose device buffers do not fit are refused (InvalidArgument naming the image size,
  // the bytes needed and the limit): no buffer may exceed CL_DEVICE_MAX_MEM_ALLOC_SIZE and all of
  // them together not CL_DEVICE_GLOBAL_MEM_SIZE. > 0: an extra, lower limit in bytes applied to
  // both (for tests, or to leave device memory to others). 0: the device's limits only.
  long long device_memory_limit_bytes = 0;

  // Returns false and fills *error ("Invalid DetectorOptions::nms_size = 4. Violated
  // constraint: nms_size is odd and >= 1") when an option is invalid. Constraints:
  // num_keypoints >= 1; nms_size odd in [1, 31]; border >= 0; score_threshold finite;
  // stability_saliency_threshold finite and >= 0; harris_k finite; device.Check.
  bool Check(std::string* error) const;
};

struct Detection {
  int width = 0;  // of the input image, pixels
  int height = 0;
  // Best first: by score, descending (ties: raster order); SS-ST / RS-ST: the salient group
  // first, each group by score (see DetectorOptions::stability).
  std::vector<Keypoint> keypoints;
  // The dense base score map (CV_32FC1, height x width) when DetectOptions::keep_maps is set.
  cv::Mat score_map;
  // The NeSS map (CV_32FC1, height x width, values in [0, 32]) of ness-st when keep_maps is set.
  cv::Mat ness_map;
};

struct DetectOptions {
  bool keep_maps = false;
};

// Milliseconds spent in the last Detect call, by stage (device times from profiling events).
struct DetectTimings {
  double upload_ms = 0;  // host wall time of the (non-blocking) upload and kernel enqueues
  double grey_ms = 0;    // detector_grey kernel
  double score_ms = 0;   // detector_score kernel
  double nms_ms = 0;     // detector_nms kernel (NMS + sub-pixel of every candidate)
  // Host wall time of the top-k selection (and kTensor refinement); with select_on_device it
  // also covers the NMS launch, the bitonic steps and the read-back of the k records.
  double select_ms = 0;
  double sort_ms = 0;       // detector_bitonic_step kernels (select_on_device only)
  double subpixel_ms = 0;   // host wall time of the kTensor refinement (0 for kNewton)
  double total_ms = 0;      // host wall time of the whole Detect call
  double stability_ms = 0;  // SS-ST / RS-ST: host wall time of the stability scoring
  int num_candidates = 0;   // NMS survivors before top-k
  int num_salient = 0;      // SS-ST / RS-ST / NeSS-ST: candidates above their saliency threshold
  int num_scored = 0;       // SS-ST / RS-ST: candidates whose stability was computed
};

class Detector {
 public:
  // Throws InvalidArgument when options.Check fails, DeviceError/BuildError on device trouble.
  static std::unique_ptr<Detector> Create(const DetectorOptions& options);
  virtual ~Detector() = default;

  // image: CV_8U, CV_16U (full range) or CV_32F (in [0, 1]) with 1, 3 (BGR, as cv::imread
  // returns) or 4 (BGRA) channels, any size >= 1 x 1. Throws InvalidArgument otherwise.
  virtual Detection Detect(const cv::Mat& image, const DetectOptions& options = {}) = 0;
  // The same for several images, results identical to Detect on each. The base detectors
  // overlap: image i + 1 is uploaded and processed on a second device queue while the host
  // selects and refines image i (not with select_on_device). last_timings(): the last image.
  virtual std::vector<Detection> DetectBatch(const std::vector<cv::Mat>& images,
                                             const DetectOptions& options = {});

  virtual const DetectorOptions& options() const = 0;
  virtual const DeviceInfo& device() const = 0;
  // Stage timings of the last Detect (zeros where a detector does not measure them).
  virtual DetectTimings last_timings() const { return {}; }
};

}  // namespace ness
