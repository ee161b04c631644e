// SPDX-License-Identifier: MIT
// Training checkpoints of `ness train`, one safetensors file each (host/nn/safetensors).
// FORMAT
// - Tensors without a prefix: the network exactly as a model file holds it (weights, biases,
//   BatchNorm gamma/beta, running_mean, running_var, num_batches_tracked; ParamSpecs names), so
//   ExtractModel() gives a loadable model.
// - Tensors "train.<key>": optimiser state, e.g. "train.adam.m.<param>", "train.adam.v.<param>".
// - __metadata__: format "ness-train-checkpoint", format_version "1", iteration (completed
//   iterations: the next batch is number `iteration`), adam_step, seed, rng (the scheduler's and
//   the homography sampler's state: both are counter-based, see counter_rng.hpp, so the state is
//   "seed/next_iteration"), best_metric / best_iteration (validation), config (the canonical JSON
//   of every option that shapes the trajectory; --resume refuses a different one), and any
//   extra keys the writer adds.
// Written through a temporary file and a rename, so a crash or a failed write leaves the
// previous checkpoint intact.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <string>

#include "host/nn/safetensors.hpp"

namespace ness::training {

struct TrainingState {
  long long iteration = 0;  // completed iterations
  long long adam_step = 0;  // t of the last Adam update
  uint64_t seed = 0;
  double best_metric = std::numeric_limits<double>::quiet_NaN();
  long long best_iteration = -1;
  std::string config;  // canonical options JSON
  std::map<std::string, std::string> extra;
  std::map<std::string, host::nn::HostTensor> model;      // network tensors by name
  std::map<std::string, host::nn::HostTensor> optimizer;  // keys without the "train." prefix
};

// Throws IoError / InvalidArgument (see WriteSafetensors).
void WriteCheckpoint(const std::string& path, const TrainingState& state);
// Throws IoError naming the file when it is missing, truncated, corrupt or not a checkpoint.
TrainingState ReadCheckpoint(const std::string& path);
// The network part of a checkpoint, as a model file's TensorFile.
host::nn::TensorFile ExtractModel(const TrainingState& state);

}  // namespace ness::training
