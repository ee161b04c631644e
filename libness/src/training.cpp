// SPDX-License-Identifier: MIT
// ness::Train: options and data checks, then the resumable loop of host/training with the
// device U-Net train step. The step needs the U-Net training engine (host/nn/unet.hpp, issue 7
// dependency); until it is part of the build, Train stops with a clear error after checking
// the options and the data lists.
#include "ness/training.hpp"

#include "ness/error.hpp"

#include "host/training/image_list.hpp"

namespace ness {

TrainingSummary Train(const TrainingOptions& options, const std::function<bool()>& stop_requested) {
  (void)stop_requested;
  std::string error;
  if (!options.Check(&error)) throw InvalidArgument(error);
  const auto train = host::training::LoadImageList(options.train_list, options.data_root);
  if (!options.val_list.empty()) {
    host::training::LoadImageList(options.val_list, options.data_root);
  }
  throw Error("ness train: " + std::to_string(train.size()) +
              " training images found, but this build has no U-Net training engine yet "
              "(host/nn/unet.hpp from the unet branch); nothing was trained");
}

}  // namespace ness
