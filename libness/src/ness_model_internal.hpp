// SPDX-License-Identifier: MIT
// Internal pieces of the NeSS model shared with the NeSS-ST detector (libness only).
#pragma once

#include <memory>
#include <opencv2/core.hpp>
#include <string>

#include "ness/ness_model.hpp"

#include "host/runtime.hpp"

namespace ness::internal {

// CV_32FC3 RGB in [0, 1] from a CV_8U / CV_16U / CV_32F image with 1 / 3 (BGR) / 4 (BGRA)
// channels; throws InvalidArgument otherwise.
cv::Mat ToRgbFloat(const cv::Mat& image);

// A model on an already opened runtime (the detector shares its device).
std::unique_ptr<NessModel> LoadNessModel(const std::string& path,
                                         std::shared_ptr<host::Runtime> runtime);

}  // namespace ness::internal
