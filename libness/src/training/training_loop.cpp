// SPDX-License-Identifier: MIT
// The outer training loop: scheduling, stepping, validating, checkpointing, logging
// (contract in training_loop.hpp).
#include "libness/src/training/training_loop.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "ness/error.hpp"

#include "base/io/atomic_file.hpp"
#include "base/util/check_options.hpp"
#include "base/util/format.hpp"
#include "libness/src/training/counter_rng.hpp"

namespace ness::training {
namespace fs = std::filesystem;
using Json = nlohmann::json;
using Clock = std::chrono::steady_clock;

std::string CheckpointPath(const std::string& dir) {
  return (fs::path(dir) / "checkpoint.safetensors").string();
}
std::string BestCheckpointPath(const std::string& dir) {
  return (fs::path(dir) / "best.safetensors").string();
}
std::string BestModelPath(const std::string& dir) {
  return (fs::path(dir) / "best_model.safetensors").string();
}
std::string LogPath(const std::string& dir) { return (fs::path(dir) / "log.jsonl").string(); }

bool LoopOptions::Check(std::string* error) const {
  auto fail = [&](const std::string& what) {
    if (error) *error = "Invalid LoopOptions::" + what;
    return false;
  };
  if (iterations < 0) return fail("iterations < 0");
  if (checkpoint_every < 1) return fail("checkpoint_every < 1");
  if (validate_every < 0) return fail("validate_every < 0");
  if (log_every < 1) return fail("log_every < 1");
  if (output_dir.empty()) return fail("output_dir is empty");
  return scheduler.Check(error);
}

namespace {

std::string FormatDuration(double s) {
  if (!std::isfinite(s) || s < 0) return "?";
  long long t = static_cast<long long>(s + 0.5);
  char buf[64];
  if (t >= 3600) {
    std::snprintf(buf, sizeof buf, "%lldh%02lldm", t / 3600, (t / 60) % 60);
  } else {
    std::snprintf(buf, sizeof buf, "%lldm%02llds", t / 60, t % 60);
  }
  return buf;
}

// Keeps the log lines of iterations <= last (those the checkpoint covers); rewrites atomically.
void TruncateLog(const std::string& path, long long last) {
  std::ifstream in(path);
  if (!in) return;
  std::string kept, line;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    Json j = Json::parse(line, nullptr, false);
    if (j.is_discarded() || !j.contains("iteration")) continue;  // a torn last line
    if (j["iteration"].get<long long>() <= last) kept += line + "\n";
  }
  in.close();
  io::WriteFileAtomic(path, kept);
}

bool Better(const ValidationResult& r, double best) {
  if (std::isnan(best)) return true;
  return r.higher_is_better ? r.value > best : r.value < best;
}

}  // namespace

LoopSummary RunTrainingLoop(TrainModel& model,
                            const std::vector<std::string>& images,
                            const LoopOptions& options,
                            const Validator& validator,
                            const std::function<bool()>& stop_requested) {
  util::ThrowIfInvalid(options);
  const int rank = options.ranks ? options.ranks->rank() : 0;
  const int num_ranks = options.ranks ? options.ranks->size() : 1;
  const bool lead = rank == 0;  // validates, logs and writes the checkpoints
  if (options.scheduler.batch_size < num_ranks)
    throw InvalidArgument("a batch of " + std::to_string(options.scheduler.batch_size) +
                          " images cannot be split over " + std::to_string(num_ranks) +
                          " ranks: use --batch >= the number of ranks");
  fs::create_directories(options.output_dir);
  const std::string ckpt_path = CheckpointPath(options.output_dir);
  const std::string log_path = LogPath(options.output_dir);

  TrainingState state;
  state.seed = options.seed;
  state.config = options.config;
  if (options.resume && fs::exists(ckpt_path)) {
    state = ReadCheckpoint(ckpt_path);
    if (state.seed != options.seed || state.config != options.config) {
      throw InvalidArgument("--resume: checkpoint '" + ckpt_path +
                            "' was written with other options (seed/config differ):\n  " +
                            state.config + " (seed " + std::to_string(state.seed) + ")\nvs\n  " +
                            options.config + " (seed " + std::to_string(options.seed) + ")");
    }
    model.Load(state);
    if (lead) TruncateLog(log_path, state.iteration);
  } else if (!options.resume && fs::exists(ckpt_path)) {
    throw InvalidArgument("output directory '" + options.output_dir +
                          "' already holds a checkpoint: pass --resume or another directory");
  } else if (!options.resume && lead) {
    std::error_code ec;
    fs::remove(log_path, ec);
  }

  LoopSummary summary;
  summary.first_iteration = summary.iteration = state.iteration;
  summary.best_metric = state.best_metric;
  summary.best_iteration = state.best_iteration;
  std::ofstream log;
  if (lead) {
    log.open(log_path, std::ios::app);
    if (!log) throw IoError("cannot open training log '" + log_path + "'");
  }

  auto checkpoint = [&](long long it) {
    if (!lead) return;
    state.iteration = it;
    model.Save(&state);
    WriteCheckpoint(ckpt_path, state);
    summary.checkpoint = ckpt_path;
  };
  auto validate = [&](long long it) {
    ValidationResult r = validator(model);
    Json j = {{"type", "validation"}, {"iteration", it}, {"metric", r.metric}, {"value", r.value}};
    std::string extras;
    for (const auto& [key, value] : r.extra) {
      j[key] = value;
      char buf[96];
      std::snprintf(buf, sizeof buf, ", %s %.6g", key.c_str(), value);
      extras += buf;
    }
    const bool better = Better(r, state.best_metric);
    if (better) {
      state.best_metric = r.value;
      state.best_iteration = it;
      state.iteration = it;
      model.Save(&state);
      WriteCheckpoint(BestCheckpointPath(options.output_dir), state);
      host::nn::WriteSafetensors(BestModelPath(options.output_dir), ExtractModel(state));
    }
    j["best"] = better;
    log << j.dump() << "\n" << std::flush;
    if (options.progress) {
      options.progress(util::Format("ness train: validation at %lld: %s = %.6g%s%s",
                                    it,
                                    r.metric.c_str(),
                                    r.value,
                                    better ? " (best)" : "",
                                    extras.c_str()));
    }
    return r;
  };

  if (state.iteration >= options.iterations) return summary;
  BatchSchedulerOptions sched = options.scheduler;
  sched.seed = options.seed;
  sched.first_iteration = state.iteration;
  sched.end_iteration = options.iterations;
  sched.slice_first = int(int64_t(sched.batch_size) * rank / num_ranks);
  sched.slice_count = int(int64_t(sched.batch_size) * (rank + 1) / num_ranks) - sched.slice_first;
  BatchScheduler scheduler(images, sched);

  const auto t_start = Clock::now();
  std::string last_val = "-";
  long long it = state.iteration;
  while (it < options.iterations) {
    TrainingBatch batch = scheduler.Next();
    const auto t0 = Clock::now();
    StepStats s = model.Step(batch, DeriveSeed(options.seed, RngStream::kHomography, it));
    const auto t1 = Clock::now();
    ++it;
    summary.iteration = it;
    summary.losses.push_back(s.loss);
    summary.step_seconds += std::chrono::duration<double>(t1 - t0).count();
    const double elapsed = std::chrono::duration<double>(t1 - t_start).count();
    const double rate = (it - summary.first_iteration) / std::max(elapsed, 1e-9);
    const SchedulerStats st = scheduler.stats();
    Json j = {{"type", "step"},
              {"iteration", it},
              {"loss", s.loss},
              {"images", s.images_counted},
              {"keypoints", s.masked_keypoints},
              {"it_per_s", rate},
              {"elapsed_s", elapsed},
              {"step_s", std::chrono::duration<double>(t1 - t0).count()},
              {"forward_s", s.forward_seconds},
              {"targets_s", s.targets_seconds},
              {"update_s", s.update_seconds},
              {"data_wait_s", st.last_wait_seconds},
              {"data_wait_total_s", st.wait_seconds}};
    if (lead) log << j.dump() << "\n" << std::flush;
    if (lead && validator && options.validate_every > 0 && it % options.validate_every == 0) {
      ValidationResult r = validate(it);
      char buf[96];
      std::snprintf(buf, sizeof buf, "%s %.4g", r.metric.c_str(), r.value);
      last_val = buf;
    }
    bool stop = stop_requested && stop_requested();
    if (options.ranks) stop = host::nn::SumOverRanks(*options.ranks, int(stop)) > 0;
    if (lead && options.progress &&
        (it % options.log_every == 0 || it == options.iterations || stop)) {
      options.progress(
          util::Format("ness train: it %lld/%lld loss %.6f %.3f it/s ETA %s data-wait %.3fs "
                       "val %s",
                       it,
                       options.iterations,
                       s.loss,
                       rate,
                       FormatDuration((options.iterations - it) / rate).c_str(),
                       st.wait_seconds,
                       last_val.c_str()));
    }
    if (stop) {
      summary.interrupted = true;
      break;
    }
    if (it % options.checkpoint_every == 0 && it < options.iterations) checkpoint(it);
  }
  scheduler.Stop();
  checkpoint(it);
  summary.data_wait_seconds = scheduler.stats().wait_seconds;
  summary.seconds = std::chrono::duration<double>(Clock::now() - t_start).count();
  summary.best_metric = state.best_metric;
  summary.best_iteration = state.best_iteration;
  if (lead && options.progress && summary.interrupted) {
    options.progress(util::Format(
        "ness train: stopped at iteration %lld; checkpoint %s (continue with --resume)",
        it,
        ckpt_path.c_str()));
  }
  return summary;
}

}  // namespace ness::training
