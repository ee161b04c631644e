// SPDX-License-Identifier: MIT
// The Shi-Tomasi / Harris / DoH / LoG detector behind ness::Detector, and what the other
// detectors share with it (internal to libness).
#pragma once

#include <chrono>
#include <memory>

#include "ness/detector.hpp"

#include "host/launch/shi_tomasi.hpp"

namespace ness::internal {

// options.kind must be kShiTomasi, kHarris, kDoH or kLoG and options.Check() must pass.
std::unique_ptr<Detector> CreateBaseDetector(const DetectorOptions& options);

// The launcher's base score map of a base detector kind; throws InvalidArgument for the others.
host::BaseScore BaseScoreOf(DetectorKind kind);

// The pipeline configuration every detector starts from: base score `kind`, and the NMS size
// and Newton sub-pixel gates of `options`.
host::ShiTomasiConfig PipelineConfig(const DetectorOptions& options, host::BaseScore kind);

// Milliseconds since `t`, for DetectTimings.
double MsSince(std::chrono::steady_clock::time_point t);

// Applies the sub-pixel policy to a raw Newton offset (one component pair).
void ApplySubpixelPolicy(SubpixelOutlier policy, float* dx, float* dy);

}  // namespace ness::internal
