// SPDX-License-Identifier: MIT
// SS-ST and RS-ST behind ness::Detector: Shi-Tomasi NMS candidates scored by lambda (or RS) on
// the device, the most stable salient ones first, then (when those are fewer than k) the most
// stable of the rest, k kept (internal).
#pragma once

#include <memory>

#include "ness/detector.hpp"

namespace ness::internal {

// options.kind must be kSsSt or kRsSt and options.Check() must pass.
std::unique_ptr<Detector> CreateStabilityDetector(const DetectorOptions& options);

}  // namespace ness::internal
