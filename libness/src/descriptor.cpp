// SPDX-License-Identifier: MIT
// Descriptors at given points through OpenCV (ness/descriptor.hpp): SIFT, RootSIFT, ORB, BRISK;
// the one implementation, used by ComputeDescriptors and by evaluation (DescribePoints).
#include "ness/descriptor.hpp"

#include <cmath>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "ness/error.hpp"

#include "base/util/check_options.hpp"
#include "base/util/enum_names.hpp"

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

constexpr util::EnumName<DescriptorKind> kDescriptorNames[] = {
    {DescriptorKind::kNone, "none"},
    {DescriptorKind::kSift, "sift"},
    {DescriptorKind::kRootSift, "rootsift"},
};

}  // namespace

std::string ToString(DescriptorKind kind) {
  return util::NameOf(kDescriptorNames, kind, "unknown");
}

DescriptorKind ParseDescriptorKind(const std::string& name) {
  if (const auto kind = util::ValueNamed(kDescriptorNames, name)) return *kind;
  throw InvalidArgument("Unknown descriptor '" + name +
                        "'; valid descriptors: " + util::NameList(kDescriptorNames));
}

bool DescriptorOptions::Check(std::string* error) const {
  if (!(keypoint_size > 0 && keypoint_size <= kMaxDescriptorKeypointSize)) {
    if (error) {
      *error = "Invalid DescriptorOptions::keypoint_size = " + std::to_string(keypoint_size) +
               ". Violated constraint: keypoint_size in (0, 1024] pixels";
    }
    return false;
  }
  return true;
}

int DescriptorSize(DescriptorKind kind) { return kind == DescriptorKind::kNone ? 0 : 128; }

int DescriptorWidth(const std::string& name) {
  if (name == "sift" || name == "rootsift") return 128;
  if (name == "orb") return 256;
  if (name == "brisk") return 512;
  throw InvalidArgument("Unknown descriptor '" + name + "'; valid: sift, rootsift, orb, brisk");
}

PointDescriptors DescribeAtPoints(const cv::Mat& image,
                                  const std::vector<cv::Point2f>& points,
                                  const std::string& name,
                                  float keypoint_size) {
  const int width = DescriptorWidth(name);
  if (!(keypoint_size > 0 && keypoint_size <= kMaxDescriptorKeypointSize))
    throw InvalidArgument("DescribeAtPoints: keypoint_size = " + std::to_string(keypoint_size) +
                          " must be in (0, 1024] pixels");
  const cv::Mat grey = ToGrey8(image);
  std::vector<cv::KeyPoint> kps;
  kps.reserve(points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    // Upright (angle 0), octave 0 (no image doubling or pyramid level); class_id: input index.
    kps.emplace_back(points[i], keypoint_size, 0.0f, 0.0f, 0, static_cast<int>(i));
  }
  cv::Mat raw;
  if (!kps.empty()) {
    if (name == "orb") {
      cv::ORB::create()->compute(grey, kps, raw);
    } else if (name == "brisk") {
      cv::BRISK::create()->compute(grey, kps, raw);
    } else {
      cv::SIFT::create()->compute(grey, kps, raw);
    }
  }
  PointDescriptors out;
  if (raw.rows != static_cast<int>(kps.size()))
    throw Error("DescribeAtPoints: OpenCV returned " + std::to_string(raw.rows) +
                " descriptors for " + std::to_string(kps.size()) + " keypoints");
  for (const auto& k : kps) out.kept.push_back(k.class_id);
  if (raw.empty()) {
    out.descriptors = cv::Mat(0, width, CV_32F);
    return out;
  }
  if (raw.depth() == CV_8U) {
    out.descriptors.create(raw.rows, raw.cols * 8, CV_32F);
    for (int r = 0; r < raw.rows; ++r)
      for (int c = 0; c < raw.cols; ++c) {
        const uint8_t byte = raw.at<uint8_t>(r, c);
        for (int b = 0; b < 8; ++b)
          out.descriptors.at<float>(r, c * 8 + b) = (byte >> b) & 1 ? 1.0f : 0.0f;
      }
    return out;
  }
  raw.convertTo(out.descriptors, CV_32F);
  if (name == "rootsift") {
    for (int i = 0; i < out.descriptors.rows; ++i) {
      float* row = out.descriptors.ptr<float>(i);
      double l1 = 0;
      for (int j = 0; j < out.descriptors.cols; ++j) l1 += std::abs(row[j]);
      const double scale = l1 > 0 ? 1.0 / l1 : 0.0;
      for (int j = 0; j < out.descriptors.cols; ++j)
        row[j] = static_cast<float>(std::sqrt(std::abs(row[j]) * scale));
    }
  }
  return out;
}

cv::Mat ComputeDescriptors(const cv::Mat& image,
                           const std::vector<Keypoint>& keypoints,
                           const DescriptorOptions& options) {
  util::ThrowIfInvalid(options);
  if (options.kind == DescriptorKind::kNone) return cv::Mat();
  std::vector<cv::Point2f> points;
  points.reserve(keypoints.size());
  for (const auto& k : keypoints) points.push_back(ToOpenCvPoint(k));
  auto d = DescribeAtPoints(image, points, ToString(options.kind), options.keypoint_size);
  if (d.kept.size() != keypoints.size())
    throw Error("ComputeDescriptors: OpenCV dropped " +
                std::to_string(keypoints.size() - d.kept.size()) + " of " +
                std::to_string(keypoints.size()) + " keypoints");
  return d.descriptors;
}

}  // namespace ness
