// SPDX-License-Identifier: MIT
// Detector kinds, option validation and the Detector factory (ness/detector.hpp).
#include "ness/detector.hpp"

#include <cmath>

#include "ness/error.hpp"

#include "base/util/check_options.hpp"
#include "base/util/enum_names.hpp"
#include "libness/src/base_detector.hpp"
#include "libness/src/ness_st_detector.hpp"
#include "libness/src/stability/stability_detector.hpp"

namespace ness {
namespace {

constexpr util::EnumName<DetectorKind> kKindNames[] = {
    {DetectorKind::kShiTomasi, "shi-tomasi"},
    {DetectorKind::kHarris, "harris"},
    {DetectorKind::kDoH, "doh"},
    {DetectorKind::kLoG, "log"},
    {DetectorKind::kSsSt, "ss-st"},
    {DetectorKind::kRsSt, "rs-st"},
    {DetectorKind::kNessSt, "ness-st"},
};

bool Fail(std::string* error,
          const std::string& field,
          const std::string& value,
          const std::string& constraint) {
  if (error) {
    *error = "Invalid DetectorOptions::" + field + " = " + value +
             ". Violated constraint: " + constraint;
  }
  return false;
}

}  // namespace

std::string ToString(DetectorKind kind) { return util::NameOf(kKindNames, kind, "unknown"); }

DetectorKind ParseDetectorKind(const std::string& name) {
  if (const auto kind = util::ValueNamed(kKindNames, name)) return *kind;
  throw InvalidArgument("Unknown detector '" + name +
                        "'; valid detectors: " + util::NameList(kKindNames));
}

bool DetectorOptions::Check(std::string* error) const {
  if (num_keypoints < 1)
    return Fail(error, "num_keypoints", std::to_string(num_keypoints), "num_keypoints >= 1");
  if (nms_size < 1 || nms_size % 2 == 0 || nms_size > 31)
    return Fail(error, "nms_size", std::to_string(nms_size), "nms_size is odd and in [1, 31]");
  if (border < 0) return Fail(error, "border", std::to_string(border), "border >= 0");
  if (!std::isfinite(score_threshold))
    return Fail(error, "score_threshold", std::to_string(score_threshold), "finite");
  if (!(std::isfinite(ness_saliency_threshold) && ness_saliency_threshold >= 0))
    return Fail(error,
                "ness_saliency_threshold",
                std::to_string(ness_saliency_threshold),
                "finite and >= 0");
  if (!(std::isfinite(stability_saliency_threshold) && stability_saliency_threshold >= 0))
    return Fail(error,
                "stability_saliency_threshold",
                std::to_string(stability_saliency_threshold),
                "finite and >= 0");
  if (!(std::isfinite(subpixel_min_det) && subpixel_min_det >= 0))
    return Fail(error, "subpixel_min_det", std::to_string(subpixel_min_det), "finite and >= 0");
  if (!(std::isfinite(subpixel_min_rel_det) && subpixel_min_rel_det >= 0))
    return Fail(
        error, "subpixel_min_rel_det", std::to_string(subpixel_min_rel_det), "finite and >= 0");
  if (device_memory_limit_bytes < 0)
    return Fail(error,
                "device_memory_limit_bytes",
                std::to_string(device_memory_limit_bytes),
                "device_memory_limit_bytes >= 0");
  if (!std::isfinite(harris_k)) return Fail(error, "harris_k", std::to_string(harris_k), "finite");
  if (kind == DetectorKind::kSsSt || kind == DetectorKind::kRsSt) {
    std::string stability_error;
    if (!stability.Check(&stability_error)) {
      if (error) *error = "Invalid DetectorOptions::stability: " + stability_error;
      return false;
    }
  }
  if (kind == DetectorKind::kNessSt && model_path.empty())
    return Fail(error, "model_path", "\"\"", "ness-st needs a model file");
  std::string device_error;
  if (!device.Check(&device_error)) {
    if (error) *error = "Invalid DetectorOptions::device: " + device_error;
    return false;
  }
  return true;
}

std::unique_ptr<Detector> Detector::Create(const DetectorOptions& options) {
  util::ThrowIfInvalid(options);
  switch (options.kind) {
    case DetectorKind::kShiTomasi:
    case DetectorKind::kHarris:
    case DetectorKind::kDoH:
    case DetectorKind::kLoG:
      return internal::CreateBaseDetector(options);
    case DetectorKind::kSsSt:
    case DetectorKind::kRsSt:
      return internal::CreateStabilityDetector(options);
    case DetectorKind::kNessSt:
      return internal::CreateNessStDetector(options);
  }
  throw InvalidArgument("DetectorOptions::kind holds an unknown value");
}

std::vector<Detection> Detector::DetectBatch(const std::vector<cv::Mat>& images,
                                             const DetectOptions& options) {
  std::vector<Detection> out;
  out.reserve(images.size());
  for (const auto& image : images) out.push_back(Detect(image, options));
  return out;
}

}  // namespace ness
