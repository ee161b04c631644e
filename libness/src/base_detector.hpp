// SPDX-License-Identifier: MIT
// The Shi-Tomasi / Harris / DoH / LoG detector behind ness::Detector (internal to libness).
#pragma once

#include <memory>

#include "ness/detector.hpp"

#include "host/launch/shi_tomasi.hpp"

namespace ness::internal {

// options.kind must be kShiTomasi, kHarris, kDoH or kLoG and options.Check() must pass.
std::unique_ptr<Detector> CreateBaseDetector(const DetectorOptions& options);

// The launcher's base score map of a base detector kind; throws InvalidArgument for the others.
host::BaseScore BaseScoreOf(DetectorKind kind);

// Applies the sub-pixel policy to a raw Newton offset (one component pair).
void ApplySubpixelPolicy(SubpixelOutlier policy, float* dx, float* dy);

}  // namespace ness::internal
