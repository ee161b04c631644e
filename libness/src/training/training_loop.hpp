// SPDX-License-Identifier: MIT
// The outer loop of `ness train`, independent of the network: batches from the
// BatchScheduler, one TrainModel::Step per iteration, validation and best-model keeping every
// validate_every iterations, checkpoints every checkpoint_every iterations and when a stop is
// requested (SIGINT/SIGTERM in the CLI), progress lines and a JSONL log.
// Resume contract: iteration i always uses batch i and homography seed DeriveSeed(seed,
// kHomography, i); the model/optimiser state is restored bit for bit from the checkpoint, so an
// interrupted and resumed run equals an uninterrupted one with the same seed.
// Files in output_dir: checkpoint.safetensors (latest), best.safetensors (best validation
// score), best_model.safetensors (its network only: a model file), log.jsonl (one JSON object per
// logged step or validation).
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "ness/progress.hpp"

#include "host/nn/collective.hpp"
#include "libness/src/training/batch_scheduler.hpp"
#include "libness/src/training/checkpoint.hpp"

namespace ness::training {

struct StepStats {
  double loss = 0;                 // the batch loss L (docs/algorithm.md section 7)
  int images_counted = 0;          // images with at least one masked keypoint
  long long masked_keypoints = 0;  // sum over the batch of mask_i
  // Where the step's time went (seconds; 0 when a model does not measure it): network forward
  // and NeSS map download, online targets, loss + backward + optimiser update.
  double forward_seconds = 0;
  double targets_seconds = 0;
  double update_seconds = 0;
};

// A network plus its optimiser. Implementations: the NeSS U-Net on the device; small host models
// in tests of this loop.
class TrainModel {
 public:
  virtual ~TrainModel() = default;
  // Forward, targets, loss, backward and one optimiser update on `batch`. homography_seed seeds
  // the iteration's random homographies.
  virtual StepStats Step(const TrainingBatch& batch, uint64_t homography_seed) = 0;
  // Writes the network and optimiser state (model, optimizer, adam_step) into *state.
  virtual void Save(TrainingState* state) const = 0;
  // Restores what Save wrote. Throws IoError when the tensors do not fit this model.
  virtual void Load(const TrainingState& state) = 0;
};

struct ValidationResult {
  std::string metric;  // e.g. "h_maa" or "mean_loss"
  double value = 0;
  bool higher_is_better = true;
  std::map<std::string, double> extra;  // further numbers for the log (e.g. mean_loss)
};

// Scores the current model on held-out data; must not change the model's state.
using Validator = std::function<ValidationResult(TrainModel&)>;

struct LoopOptions {
  long long iterations = 1000;  // total iterations of the run (resume continues up to it)
  int checkpoint_every = 500;   // iterations between checkpoints (>= 1)
  int validate_every = 1000;    // iterations between validations (0: never)
  int log_every = 10;           // iterations between stderr lines (every step goes to JSONL)
  std::string output_dir;       // required
  bool resume = false;          // continue from output_dir/checkpoint.safetensors
  uint64_t seed = 0;
  std::string config;               // canonical JSON of the trajectory-shaping options
  BatchSchedulerOptions scheduler;  // seed, first/end iteration are set by the loop
  ProgressCallback progress;        // progress lines; empty: none
  // Data-parallel training (docs/training.md): the ranks, each running this loop with its own
  // model (the same weights; TrainModel::Step exchanges what the batch needs). Rank r builds
  // slots [B r / R, B (r + 1) / R) of every batch (B = scheduler.batch_size >= R); rank 0 alone
  // validates, logs, prints progress and writes checkpoints; a stop requested on any rank stops
  // all of them after the same iteration. nullptr: one process.
  host::nn::Collective* ranks = nullptr;

  bool Check(std::string* error) const;
};

struct LoopSummary {
  long long first_iteration = 0;  // iterations done before this call (resume)
  long long iteration = 0;        // completed iterations at exit
  bool interrupted = false;       // stop requested
  std::vector<double> losses;     // of the steps run in this call
  double seconds = 0;
  double data_wait_seconds = 0;  // total consumer wait for batches
  double step_seconds = 0;       // total time in TrainModel::Step
  double best_metric = 0;
  long long best_iteration = -1;
  std::string checkpoint;  // path of the last checkpoint written
};

// Runs until options.iterations are complete or stop_requested() returns true (polled after
// every step). Throws InvalidArgument / IoError (bad options, resume mismatch, bad images).
LoopSummary RunTrainingLoop(TrainModel& model,
                            const std::vector<std::string>& images,
                            const LoopOptions& options,
                            const Validator& validator = nullptr,
                            const std::function<bool()>& stop_requested = nullptr);

// Output file names inside output_dir.
std::string CheckpointPath(const std::string& output_dir);
std::string BestCheckpointPath(const std::string& output_dir);
// The network part of the best checkpoint as a model file (ness extract / eval --model).
std::string BestModelPath(const std::string& output_dir);
std::string LogPath(const std::string& output_dir);

}  // namespace ness::training
