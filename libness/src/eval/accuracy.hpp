// SPDX-License-Identifier: MIT
// The accuracy curve and its mean, shared by the homography and pose protocols
// (docs/evaluation.md sections 4 and 5); defined in eval_result.cpp.
#pragma once

#include <vector>

namespace ness {

// Accuracy curve: acc(tau) = fraction of `errors` <= tau (inclusive), for every tau; +inf and
// NaN errors count as failures. Empty errors give zeros.
std::vector<double> AccuracyCurve(const std::vector<double>& errors,
                                  const std::vector<double>& thresholds);
// Mean of the accuracy curve (the authors' discrete mAA, no 0 point).
double MeanOf(const std::vector<double>& values);

}  // namespace ness
