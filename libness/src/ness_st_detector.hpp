// SPDX-License-Identifier: MIT
// The NeSS-ST detector behind ness::Detector (docs/algorithm.md section 3; internal to libness).
#pragma once

#include <memory>

#include "ness/detector.hpp"

namespace ness::internal {

// options.kind == kNessSt, options.Check() passed (model_path set). Throws IoError for a bad
// model file.
std::unique_ptr<Detector> CreateNessStDetector(const DetectorOptions& options);

}  // namespace ness::internal
