// SPDX-License-Identifier: MIT
// Validation of `ness train`: a small HPatches-format homography benchmark made
// once from the held-out photos (the caller's HomographyValidation, in <output_dir>/validation/),
// scored with NeSS-ST under the current weights (H-mAA, the metric that keeps best.safetensors),
// plus the mean inference-mode loss on fixed crops of the same photos. Shi-Tomasi on the same
// sequences is scored once, as the reference line in the log.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "ness/training.hpp"

#include "libness/src/training/batch_scheduler.hpp"
#include "libness/src/training/training_loop.hpp"
#include "libness/src/training/unet_trainer.hpp"

namespace ness::internal {

class TrainingValidator {
 public:
  // val_images: the held-out photos (LoadImageList of options.val_list). Builds the benchmark
  // (or reuses one already in output_dir/validation/ with the same settings) and decodes the
  // fixed loss crops. Throws IoError / InvalidArgument.
  TrainingValidator(const TrainingOptions& options,
                    const std::vector<std::string>& val_images,
                    HomographyValidation validation);

  // Scores the trainer's current weights; changes no training state.
  training::ValidationResult Run(training::UNetTrainer<float>& trainer);

 private:
  TrainingOptions options_;
  HomographyValidation validation_;
  std::string dir_, bench_;
  std::vector<training::TrainingBatch> loss_batches_;
  double shi_tomasi_maa_ = -1;
};

}  // namespace ness::internal
