// SPDX-License-Identifier: MIT
// SS-ST and RS-ST behind ness::Detector (spec section 5): Shi-Tomasi NMS candidates with
// S > t_Shi, scored by lambda (or RS) on the device, the k most stable kept (internal).
#pragma once

#include <memory>

#include "ness/detector.hpp"

namespace ness::internal {

// options.kind must be kSsSt or kRsSt and options.Check() must pass.
std::unique_ptr<Detector> CreateStabilityDetector(const DetectorOptions& options);

}  // namespace ness::internal
