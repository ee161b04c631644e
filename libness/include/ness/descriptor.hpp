// SPDX-License-Identifier: MIT
// Descriptors at detected keypoints, through OpenCV (for `ness extract` and for evaluation):
// SIFT and RootSIFT at one fixed patch size, upright (angle 0, as the paper evaluates without
// orientation), or none. The image is converted to 8-bit grey (0.299 R + 0.587 G + 0.114 B).
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "ness/keypoint.hpp"

namespace ness {

enum class DescriptorKind { kNone, kSift, kRootSift };

// "none", "sift", "rootsift".
std::string ToString(DescriptorKind kind);
// Inverse of ToString; throws InvalidArgument listing the valid names.
DescriptorKind ParseDescriptorKind(const std::string& name);

struct DescriptorOptions {
  DescriptorKind kind = DescriptorKind::kSift;
  // cv::KeyPoint::size given to cv::SIFT::compute, in pixels of the input image. SIFT's 4 x 4
  // grid of cells spans 6 x keypoint_size pixels (cells of 1.5 x keypoint_size), so the default
  // 8 describes a 48 x 48 pixel patch around each keypoint.
  float keypoint_size = 8.0f;

  // Returns false and fills *error when an option is invalid (keypoint_size finite and > 0).
  bool Check(std::string* error) const;
};

// Number of floats per descriptor: 128 for SIFT and RootSIFT, 0 for none.
int DescriptorSize(DescriptorKind kind);

// One row per keypoint, in the order given: N x 128 CV_32F (SIFT: OpenCV's values, L2-normalised
// and scaled to [0, 512) as OpenCV does, so they round to uint8 for COLMAP; RootSIFT: SIFT
// L1-normalised then square-rooted, so every row has unit L2 norm). kNone: an empty Mat.
// image: as Detector::Detect accepts (CV_8U/16U/32F, 1/3/4 channels). Keypoints use
// ness::ToOpenCvPoint. Throws InvalidArgument on a bad image or options.
cv::Mat ComputeDescriptors(const cv::Mat& image,
                           const std::vector<Keypoint>& keypoints,
                           const DescriptorOptions& options);

}  // namespace ness
