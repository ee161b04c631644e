// SPDX-License-Identifier: MIT
// Checkpoint files of `ness train` on safetensors (format in checkpoint.hpp).
#include "libness/src/training/checkpoint.hpp"

#include <cstdio>
#include <cstdlib>

#include "ness/error.hpp"

namespace ness::training {
namespace {

constexpr const char* kFormat = "ness-train-checkpoint";
constexpr const char* kFormatVersion = "1";
constexpr const char* kTrainPrefix = "train.";

std::string DoubleString(double v) {
  if (std::isnan(v)) return "nan";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

long long ParseInt(const std::map<std::string, std::string>& meta,
                   const std::string& key,
                   const std::string& path) {
  auto it = meta.find(key);
  if (it == meta.end()) throw IoError("checkpoint '" + path + "': metadata '" + key + "' missing");
  char* end = nullptr;
  long long v = std::strtoll(it->second.c_str(), &end, 10);
  if (it->second.empty() || *end != '\0') {
    throw IoError("checkpoint '" + path + "': metadata '" + key + "' = '" + it->second +
                  "' is not an integer");
  }
  return v;
}

}  // namespace

void WriteCheckpoint(const std::string& path, const TrainingState& state) {
  host::nn::TensorFile file;
  for (const auto& [name, t] : state.model) {
    if (name.rfind(kTrainPrefix, 0) == 0) {
      throw InvalidArgument("model tensor '" + name + "' uses the reserved prefix 'train.'");
    }
    file.tensors[name] = t;
  }
  for (const auto& [key, t] : state.optimizer) file.tensors[kTrainPrefix + key] = t;
  file.metadata = state.extra;
  file.metadata["format"] = kFormat;
  file.metadata["format_version"] = kFormatVersion;
  file.metadata["iteration"] = std::to_string(state.iteration);
  file.metadata["adam_step"] = std::to_string(state.adam_step);
  file.metadata["seed"] = std::to_string(state.seed);
  file.metadata["rng"] = "counter-based: seed " + std::to_string(state.seed) + ", next_iteration " +
                         std::to_string(state.iteration);
  file.metadata["best_metric"] = DoubleString(state.best_metric);
  file.metadata["best_iteration"] = std::to_string(state.best_iteration);
  file.metadata["config"] = state.config;
  host::nn::WriteSafetensors(path, file);
}

TrainingState ReadCheckpoint(const std::string& path) {
  host::nn::TensorFile file = host::nn::ReadSafetensors(path);
  auto& meta = file.metadata;
  auto format = meta.find("format");
  if (format == meta.end() || format->second != kFormat) {
    throw IoError("checkpoint '" + path + "': not a ness training checkpoint (metadata format '" +
                  (format == meta.end() ? std::string("missing") : format->second) + "')");
  }
  if (meta["format_version"] != kFormatVersion) {
    throw IoError("checkpoint '" + path + "': unsupported format_version '" +
                  meta["format_version"] + "' (this build reads " + kFormatVersion + ")");
  }
  TrainingState state;
  state.iteration = ParseInt(meta, "iteration", path);
  state.adam_step = ParseInt(meta, "adam_step", path);
  const std::string& seed = meta["seed"];
  char* end = nullptr;
  state.seed = std::strtoull(seed.c_str(), &end, 10);
  if (seed.empty() || *end != '\0') throw IoError("checkpoint '" + path + "': bad seed metadata");
  state.best_iteration = ParseInt(meta, "best_iteration", path);
  const std::string& best = meta["best_metric"];
  state.best_metric =
      best == "nan" ? std::numeric_limits<double>::quiet_NaN() : std::strtod(best.c_str(), nullptr);
  state.config = meta["config"];
  if (state.iteration < 0 || state.adam_step < 0) {
    throw IoError("checkpoint '" + path + "': negative iteration or adam_step");
  }
  for (const char* key : {"format",
                          "format_version",
                          "iteration",
                          "adam_step",
                          "seed",
                          "rng",
                          "best_metric",
                          "best_iteration",
                          "config"}) {
    meta.erase(key);
  }
  state.extra = meta;
  for (auto& [name, t] : file.tensors) {
    if (name.rfind(kTrainPrefix, 0) == 0) {
      state.optimizer[name.substr(6)] = std::move(t);
    } else {
      state.model[name] = std::move(t);
    }
  }
  return state;
}

host::nn::TensorFile ExtractModel(const TrainingState& state) {
  host::nn::TensorFile file;
  file.tensors = state.model;
  file.metadata["source"] = "ness train, iteration " + std::to_string(state.iteration);
  return file;
}

}  // namespace ness::training
