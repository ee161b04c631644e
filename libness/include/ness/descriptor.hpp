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

// Largest keypoint size (cv::KeyPoint::size, pixels) a descriptor is computed for. OpenCV's SIFT
// overflows its patch radius (and corrupts the heap) near 4e8; past the image diagonal a larger
// size only costs time, so 1024 px (a 6144 px patch) is far beyond any useful value.
constexpr float kMaxDescriptorKeypointSize = 1024.0f;

struct DescriptorOptions {
  DescriptorKind kind = DescriptorKind::kSift;
  // cv::KeyPoint::size given to cv::SIFT::compute, in pixels of the input image. SIFT's 4 x 4
  // grid of cells spans 6 x keypoint_size pixels (cells of 1.5 x keypoint_size), so the default
  // 8 describes a 48 x 48 pixel patch around each keypoint.
  float keypoint_size = 8.0f;

  // Returns false and fills *error when an option is invalid (keypoint_size in
  // (0, kMaxDescriptorKeypointSize]).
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

// The one descriptor implementation, shared by ComputeDescriptors and evaluation
// (ness/eval/eval_features.hpp DescribePoints). name: "sift", "rootsift" (as above), "orb" or
// "brisk" (OpenCV's binary descriptors, unpacked to one 0/1 float per bit, bit b of byte c at
// column 8 c + b, so that squared L2 equals the Hamming distance: 256 and 512 floats). Every point
// is upright (angle 0), octave 0, cv::KeyPoint::size = keypoint_size (> 0); points are in OpenCV's
// convention (pixel centres at integers). image: as ComputeDescriptors accepts.
struct PointDescriptors {
  cv::Mat descriptors;    // CV_32F, one row per kept point (0 rows: still the right width)
  std::vector<int> kept;  // input index of each row, in input order (ORB and BRISK drop points
                          // too close to the border; SIFT keeps all)
};
PointDescriptors DescribeAtPoints(const cv::Mat& image,
                                  const std::vector<cv::Point2f>& points,
                                  const std::string& name,
                                  float keypoint_size);
// The width DescribeAtPoints gives `name` (128, 128, 256, 512); throws InvalidArgument listing
// the valid names for any other.
int DescriptorWidth(const std::string& name);

}  // namespace ness
