// SPDX-License-Identifier: MIT
// SIFT / RootSIFT descriptors at given keypoints through cv::SIFT::compute (ness/descriptor.hpp).
#include "ness/descriptor.hpp"

#include <cmath>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "ness/error.hpp"

namespace ness {
namespace {

// 8-bit grey with the detector's weights (cv::cvtColor BGR2GRAY uses the same 0.299/0.587/0.114).
cv::Mat ToGrey8(const cv::Mat& image) {
  if (image.empty()) throw InvalidArgument("ComputeDescriptors: the image is empty");
  const int depth = image.depth();
  if (depth != CV_8U && depth != CV_16U && depth != CV_32F)
    throw InvalidArgument("ComputeDescriptors: unsupported pixel depth (need 8U, 16U or 32F)");
  cv::Mat grey;
  switch (image.channels()) {
    case 1:
      grey = image;
      break;
    case 3:
      cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
      break;
    case 4:
      cv::cvtColor(image, grey, cv::COLOR_BGRA2GRAY);
      break;
    default:
      throw InvalidArgument("ComputeDescriptors: unsupported channel count (need 1, 3 or 4)");
  }
  if (depth == CV_8U) return grey;
  cv::Mat out;
  grey.convertTo(out, CV_8U, depth == CV_16U ? 255.0 / 65535.0 : 255.0);
  return out;
}

}  // namespace

std::string ToString(DescriptorKind kind) {
  switch (kind) {
    case DescriptorKind::kNone:
      return "none";
    case DescriptorKind::kSift:
      return "sift";
    case DescriptorKind::kRootSift:
      return "rootsift";
  }
  return "unknown";
}

DescriptorKind ParseDescriptorKind(const std::string& name) {
  if (name == "none") return DescriptorKind::kNone;
  if (name == "sift") return DescriptorKind::kSift;
  if (name == "rootsift") return DescriptorKind::kRootSift;
  throw InvalidArgument("Unknown descriptor '" + name +
                        "'; valid descriptors: none, sift, rootsift");
}

bool DescriptorOptions::Check(std::string* error) const {
  if (!(std::isfinite(keypoint_size) && keypoint_size > 0)) {
    if (error) {
      *error = "Invalid DescriptorOptions::keypoint_size = " + std::to_string(keypoint_size) +
               ". Violated constraint: keypoint_size is finite and > 0";
    }
    return false;
  }
  return true;
}

int DescriptorSize(DescriptorKind kind) { return kind == DescriptorKind::kNone ? 0 : 128; }

cv::Mat ComputeDescriptors(const cv::Mat& image,
                           const std::vector<Keypoint>& keypoints,
                           const DescriptorOptions& options) {
  std::string error;
  if (!options.Check(&error)) throw InvalidArgument(error);
  if (options.kind == DescriptorKind::kNone) return cv::Mat();
  const cv::Mat grey = ToGrey8(image);
  std::vector<cv::KeyPoint> cv_keypoints;
  cv_keypoints.reserve(keypoints.size());
  for (const auto& k : keypoints) {
    // angle 0 (upright), octave 0 (no image doubling or pyramid level).
    cv_keypoints.emplace_back(ToOpenCvPoint(k), options.keypoint_size, 0.0f, k.score, 0);
  }
  cv::Mat descriptors;
  if (!cv_keypoints.empty()) {
    auto sift = cv::SIFT::create();
    sift->compute(grey, cv_keypoints, descriptors);
  }
  if (descriptors.rows != static_cast<int>(keypoints.size())) {
    throw Error("ComputeDescriptors: OpenCV returned " + std::to_string(descriptors.rows) +
                " descriptors for " + std::to_string(keypoints.size()) + " keypoints");
  }
  if (keypoints.empty()) return cv::Mat(0, 128, CV_32F);
  if (options.kind == DescriptorKind::kRootSift) {
    for (int i = 0; i < descriptors.rows; ++i) {
      float* row = descriptors.ptr<float>(i);
      double l1 = 0;
      for (int j = 0; j < descriptors.cols; ++j) l1 += std::abs(row[j]);
      const double scale = l1 > 0 ? 1.0 / l1 : 0.0;
      for (int j = 0; j < descriptors.cols; ++j)
        row[j] = static_cast<float>(std::sqrt(std::abs(row[j]) * scale));
    }
  }
  return descriptors;
}

}  // namespace ness
