// SPDX-License-Identifier: MIT
// The homography validation of ness::Train (ness/training.hpp, docs/algorithm.md section 7): the
// held-out HPatches-format benchmark made with MakeHomographyBenchmark and scored with
// EvaluateHomography (H-mAA).
#pragma once

#include "ness/training.hpp"

namespace ness {

// Benchmarks of options.val_image_width x val_image_height, seeded with options.seed; scores with
// options.val_num_keypoints keypoints on options.device (dataset "ness-train-validation").
HomographyValidation MakeHomographyValidation(const TrainingOptions& options);

}  // namespace ness
