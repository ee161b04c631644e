// SPDX-License-Identifier: MIT
// The Shi-Tomasi / Harris / DoH / LoG detector behind ness::Detector, and what the other
// detectors share with it (internal to libness).
#pragma once

#include <chrono>
#include <map>
#include <memory>
#include <string>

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

// The kernel times of a detection (ms per kernel name, as KernelTimer::Collect gives them) into
// grey_ms, score_ms, nms_ms and sort_ms; kernels that did not run count 0.
void SetKernelTimings(const std::map<std::string, double>& kernel_ms, DetectTimings* timings);

// Applies the sub-pixel policy to a raw Newton offset (one component pair).
void ApplySubpixelPolicy(SubpixelOutlier policy, float* dx, float* dy);

}  // namespace ness::internal
