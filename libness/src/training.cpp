// SPDX-License-Identifier: MIT
// ness::Train: options and data checks, then the resumable loop of libness/src/training with the
// device U-Net train step (libness/src/training/unet_trainer) and, when a validation list is given,
// the validator (libness/src/training/training_validation) over the caller's HomographyValidation.
#include "ness/training.hpp"

#include <algorithm>
#include <cstdio>
#include <memory>

#include "ness/device.hpp"
#include "ness/error.hpp"

#include "base/util/check_options.hpp"
#include "host/runtime.hpp"
#include "libness/src/training/image_list.hpp"
#include "libness/src/training/mpi_world.hpp"
#include "libness/src/training/training_loop.hpp"
#include "libness/src/training/training_validation.hpp"
#include "libness/src/training/unet_trainer.hpp"

namespace ness {

namespace {

// Train on this process's rank of `ranks` (nullptr: the only process).
TrainingSummary TrainRank(const TrainingOptions& options,
                          const std::function<bool()>& stop_requested,
                          const HomographyValidation& validation,
                          host::nn::Collective* ranks) {
  const bool lead = !ranks || ranks->rank() == 0;
  const bool validates = !options.val_list.empty() && options.validate_every > 0;
  if (validates && !(validation.make_benchmark && validation.score))
    throw InvalidArgument(
        "Train: a validation list needs a HomographyValidation "
        "(ness/eval/training_validation.hpp)");
  const auto train = training::LoadImageList(options.train_list, options.data_root);
  std::vector<std::string> val;
  if (!options.val_list.empty()) val = training::LoadImageList(options.val_list, options.data_root);

  auto runtime = host::Runtime::Create(options.device);
  training::UNetTrainer<float> trainer(runtime, options);
  trainer.SetCollective(ranks);

  training::LoopOptions lo;
  lo.iterations = options.iterations;
  lo.checkpoint_every = options.checkpoint_every;
  lo.validate_every = options.validate_every;
  lo.log_every = options.log_every;
  lo.progress = options.progress;
  lo.ranks = ranks;
  lo.output_dir = options.output_dir;
  lo.resume = options.resume;
  lo.seed = options.seed;
  lo.config = options.TrajectoryConfig();
  lo.scheduler.crop_size = options.crop_size;
  lo.scheduler.batch_size = options.batch_size;
  lo.scheduler.num_workers = options.workers;
  lo.scheduler.queue_capacity = options.queue_capacity;
  lo.scheduler.skip_bad_images = options.skip_bad_images;
  lo.scheduler.photometric = options.photometric;

  std::unique_ptr<internal::TrainingValidator> validator;
  training::Validator validate;
  if (!val.empty() && validates && lead) {
    validator = std::make_unique<internal::TrainingValidator>(options, val, validation);
    validate = [&](training::TrainModel&) { return validator->Run(trainer); };
  }
  const training::LoopSummary s =
      training::RunTrainingLoop(trainer, train, lo, validate, stop_requested);

  TrainingSummary out;
  out.first_iteration = s.first_iteration;
  out.iteration = s.iteration;
  out.interrupted = s.interrupted;
  out.final_loss = s.losses.empty() ? 0.0 : s.losses.back();
  out.seconds = s.seconds;
  out.iterations_per_second = s.seconds > 0 ? (s.iteration - s.first_iteration) / s.seconds : 0.0;
  out.data_wait_seconds = s.data_wait_seconds;
  out.best_metric = s.best_metric;
  out.best_iteration = s.best_iteration;
  out.checkpoint = s.checkpoint;
  if (ranks) {
    out.rank = ranks->rank();
    out.ranks = ranks->size();
    out.bytes_sent_per_step =
        s.iteration > s.first_iteration
            ? double(ranks->bytes_sent) / double(s.iteration - s.first_iteration)
            : 0.0;
  }
  return out;
}

}  // namespace

TrainingSummary Train(const TrainingOptions& options,
                      const std::function<bool()>& stop_requested,
                      const HomographyValidation& validation) {
  util::ThrowIfInvalid(options);
  // Under mpirun: one rank per process, each with its slice of every batch (docs/training.md).
  host::nn::Collective* ranks = training::MpiWorld();
  if (!ranks) return TrainRank(options, stop_requested, validation, nullptr);
  try {
    // A device list ("0,1", "all") gives rank r its entry r modulo the list's length.
    TrainingOptions rank_options = options;
    const std::vector<DeviceInfo> devices = SelectDevices(options.device);
    rank_options.device =
        OptionsFor(options.device, devices[size_t(ranks->rank()) % devices.size()]);
    return TrainRank(rank_options, stop_requested, validation, ranks);
  } catch (const std::exception& e) {
    // The other ranks would wait for this one in their next exchange: end them all.
    std::fprintf(
        stderr, "ness: error: rank %d of %d: %s\n", ranks->rank(), ranks->size(), e.what());
    std::fflush(stderr);
    ranks->Abort(1);
    throw;  // not reached: Abort ends the process
  }
}

}  // namespace ness
