// SPDX-License-Identifier: MIT
// The stability score SS (lambda) and the repeatability score RS of keypoints (docs/algorithm.md
// section 5, paper Sec. 3.2 and supplement): m random homographies of a small patch, re-detection
// of the Shi-Tomasi maximum in each warped patch, and the spread of the re-detected points mapped
// back. The homographies are sampled on the host; the per-keypoint work runs on the OpenCL device.
#pragma once

#include <cstdint>
#include <memory>
#include <opencv2/core.hpp>
#include <random>
#include <string>
#include <vector>

#include "ness/device.hpp"
#include "ness/keypoint.hpp"

namespace ness {

struct StabilityOptions {
  // The central window (odd, pixels) in which the maximum is re-detected: the NMS size.
  // Paper Sec. 3.4 / authors: 5.
  int nms_size = 5;
  // Margin around that window (pixels, >= 1) so that its Shi-Tomasi scores (3x3 derivative and
  // 3x3 window) only see patch pixels. Authors: 2, giving the patch size p = 9.
  int border = 2;
  // d: the size of the homography's reference square relative to the patch (> 1). The patch is
  // sampled in a ps x ps frame, ps = floor(p * d) // 2 * 2 + 1. Supplement / authors: 2.0 (ps 19).
  double scale_factor = 2.0;
  // m: homographies per image (or per batch). Paper Sec. 3.4: 100.
  int num_homographies = 100;
  // Seed of the homography sampler (std::mt19937_64); same seed, same homographies.
  uint64_t seed = 0;
  // t_Shi of the training mask (a keypoint's loss counts when its Shi-Tomasi S > this, [0, 1]
  // grey scale), carried with the stability settings for the trainer, which sets it from
  // TrainingOptions::shi_threshold. Paper Sec. 3.3 / supplement: 0.005. Neither the scorer nor
  // SS-ST / RS-ST use it (their saliency threshold is DetectorOptions::
  // stability_saliency_threshold).
  float shi_threshold = 0.005f;
  // RS counts the homographies with |e|_inf <= this (pixels). Authors' code: 0.5.
  float repeat_epsilon = 0.5f;

  int patch_size() const { return nms_size + 2 * border; }  // p
  int scaled_patch_size() const;                            // ps (odd)

  // Returns false and fills *error ("Invalid StabilityOptions::nms_size = 4. Violated
  // constraint: nms_size is odd and >= 1") when an option is invalid.
  bool Check(std::string* error) const;
};

// H_warped_from_patch: maps the ps x ps reference patch frame (continuous coordinates in
// [0, ps], pixel-centre convention) to the warped frame. Row-major 3x3.
using Homography = cv::Matx33d;

// Draws sets of m homographies as in docs/algorithm.md section 5: the corners of the unit square
// inset by outer = 0.5 - 0.5 / h (h = d / 2 + 0.5), then the left edge moved right by l ~ U(0,
// inner), the right edge left by U(0, inner), and a keystone q ~ U(-inner, inner) (inner = 0.5 / h
// - 0.5 / h^2), both corner sets scaled by ps, H solved by an 8-unknown DLT (Eigen, double).
class HomographySampler {
 public:
  explicit HomographySampler(const StabilityOptions& options);  // seeds with options.seed
  // The next m homographies (advances the generator). Deterministic for a given seed.
  std::vector<Homography> Sample();
  // The next homography alone, and the four target corners (in ps units) it maps
  // (0,0), (0,ps), (ps,ps), (ps,0) to, in that order.
  Homography SampleOne(std::vector<cv::Point2d>* target_corners = nullptr);

 private:
  double Uniform01();
  StabilityOptions options_;
  std::mt19937_64 rng_;
};

// The homography (DLT, 8 unknowns, h33 = 1) mapping src[i] to dst[i], i < 4. Throws
// InvalidArgument when the points are degenerate.
Homography HomographyFromCorners(const std::vector<cv::Point2d>& src,
                                 const std::vector<cv::Point2d>& dst);

// lambda and RS of each keypoint of one image.
struct StabilityResult {
  std::vector<float> lambda;         // largest eigenvalue of Sigma, pixels^2 (>= 0)
  std::vector<float> repeatability;  // RS in [0, 1]
};

// Computes SS / RS for keypoints given as integer pixels (col i, row j), i.e. at the pixel
// centre (i + 0.5, j + 0.5); 0 <= i < width, 0 <= j < height. The image is sampled with zero
// padding outside. One Scorer keeps its device, programs and buffers: reuse it. Not thread-safe.
class StabilityScorer {
 public:
  // Throws InvalidArgument when options.Check fails, DeviceError/BuildError on device trouble.
  static std::unique_ptr<StabilityScorer> Create(const StabilityOptions& options,
                                                 const DeviceOptions& device = {});
  virtual ~StabilityScorer() = default;

  // gray: CV_32FC1 in [0, 1]. Draws a fresh set of m homographies from the scorer's sampler
  // (seeded by options.seed), readable afterwards with last_homographies().
  virtual StabilityResult Compute(const cv::Mat& gray, const std::vector<cv::Point>& pixels) = 0;
  // The same with explicit homographies (any count >= 1; each must be invertible and keep the
  // back-projected patch within 64 pixels of the keypoint). Throws InvalidArgument otherwise.
  virtual StabilityResult Compute(const cv::Mat& gray,
                                  const std::vector<cv::Point>& pixels,
                                  const std::vector<Homography>& homographies) = 0;
  // Several images in one launch sharing one fresh set of homographies (docs/algorithm.md section
  // 5).
  virtual std::vector<StabilityResult> ComputeBatch(
      const std::vector<cv::Mat>& grays, const std::vector<std::vector<cv::Point>>& pixels) = 0;
  virtual std::vector<StabilityResult> ComputeBatch(
      const std::vector<cv::Mat>& grays,
      const std::vector<std::vector<cv::Point>>& pixels,
      const std::vector<Homography>& homographies) = 0;

  // The homographies of the last Compute / ComputeBatch call.
  virtual const std::vector<Homography>& last_homographies() const = 0;
  // "stability_displacements: 3.1 ms (1 launches)" lines for every kernel run so far.
  virtual std::string TimingReport() = 0;
  virtual const StabilityOptions& options() const = 0;
  virtual const DeviceInfo& device() const = 0;
};

// The grey image of docs/algorithm.md section 1 (0.299 R + 0.587 G + 0.114 B, float in [0, 1],
// CV_32FC1) from a CV_8U / CV_16U / CV_32F image with 1, 3 (BGR) or 4 (BGRA) channels.
cv::Mat ToGrayFloat(const cv::Mat& image);

// The integer pixel of a keypoint (floor of its pixel-centre coordinates), clamped to the image.
cv::Point KeypointPixel(const Keypoint& keypoint, int width, int height);

// Fills keypoint.stability (lambda) for every keypoint of `image` (any type ToGrayFloat takes),
// each evaluated at its integer pixel (KeypointPixel): the `ness extract --with-stability` path.
// With `homographies` null a fresh set is drawn from the scorer's sampler; pass a fixed set
// (HomographySampler(options).Sample() once) to make every image's values independent of the
// order images are processed in. Returns the RS values in the same order.
std::vector<float> AnnotateStability(StabilityScorer& scorer,
                                     const cv::Mat& image,
                                     std::vector<Keypoint>* keypoints,
                                     const std::vector<Homography>* homographies = nullptr);

}  // namespace ness
