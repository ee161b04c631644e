// SPDX-License-Identifier: MIT
// Training the NeSS regressor from images only (docs/algorithm.md section 7): options with the
// paper's defaults, and Train(), which runs the resumable loop (checkpoints every N iterations
// and on a stop request, validation, best model, JSONL log) in options.output_dir.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <string>

#include "ness/detector.hpp"
#include "ness/device.hpp"
#include "ness/progress.hpp"

namespace ness {

// What the network regresses: the stability score lambda (NeSS-ST, default) or the
// repeatability score (NeRS-ST ablation).
enum class TrainingTarget { kStability, kRepeatability };
// "stability" / "repeatability"; Parse throws InvalidArgument listing the valid names.
std::string ToString(TrainingTarget target);
TrainingTarget ParseTrainingTarget(const std::string& name);

// Pixels of one training batch (crop_size^2 x batch_size), at most: the U-Net's activations and
// gradients take about 1 KB per pixel, so 2^26 pixels already need tens of GB.
constexpr double kMaxTrainingBatchPixels = 67108864.0;

struct TrainingOptions {
  // Data. train_list: a data_lists/ text file (paths relative to data_root, or to the list's
  // folder when data_root is empty) or a folder of images. val_list: held-out validation photos,
  // the same forms, or empty for no validation. Validation (every validate_every iterations):
  // homography mAA of NeSS-ST with the current weights on HPatches-format sequences made once
  // from these photos (HomographyValidation below, in output_dir/validation/), the metric that
  // picks best.safetensors, and the mean loss (inference mode) on fixed crops of them.
  std::string train_list;
  std::string val_list;
  std::string data_root;
  std::string output_dir;  // checkpoints, best model, log.jsonl (required)

  // Batches (paper: MegaDepth, random 560 x 560 crops, batch 7). crop_size: a multiple of the
  // network's size multiple (16) in [16, 4096]; batch_size in [1, 1024]; together at most
  // kMaxTrainingBatchPixels pixels per batch.
  int crop_size = 560;
  int batch_size = 7;
  // 8 epochs of 23 100 crops at batch 7 (paper) = 26 400 iterations.
  long long iterations = 26400;

  // Optimiser (paper: Adam, lr 1e-4).
  double learning_rate = 1e-4;

  // Online ground truth (docs/algorithm.md sections 5 and 7; authors' configuration).
  int num_keypoints = 1024;    // n: keypoints per image selected with the current NeSS (<= 1e6)
  int num_homographies = 100;  // m: fresh homographies per iteration, shared by the batch (<= 1e4)
  double scale_factor = 2.0;   // d: homography reference square / patch
  int nms_size = 5;            // NMS window on the base score
  int stability_border = 2;    // patch margin of the stability score (p = nms + 2 * border)
  float shi_threshold = 0.005f;  // t_Shi: mask s_i > t_Shi ([0, 1] grey scale)
  // Candidates closer than this to an edge are never selected; -1: ps + floor(4 d) = 27.
  int border = -1;
  float min_ness = 0.0f;  // NeSS output clamp [min_ness, max_ness] (authors: [0, 32])
  float max_ness = 32.0f;
  DetectorKind base_detector = DetectorKind::kShiTomasi;  // harris/doh/log: NeSS-Harris etc.
  TrainingTarget target = TrainingTarget::kStability;     // repeatability: NeRS-ST
  // Loss weight, in [0, 1], of the selected candidates with s_i <= t_Shi, with their measured
  // lambda as the target (0: the paper's mask, which never shows them to the loss although
  // inference ranks them with the others; see docs/training.md).
  float weak_weight = 0.0f;
  // Photometric augmentation strength in [0, 1] (0: off): every crop gets a random gain, bias,
  // gamma and Gaussian noise, drawn from the seed and the sample (docs/training.md).
  float photometric = 0.0f;
  // Initial weights from a model file (safetensors of the same width) instead of the seeded
  // initialisation: fine-tuning. Empty: from the seed. Recorded by sha256 in the trajectory.
  std::string init_model;

  // Network: base width w of the U-Net (paper 16; smaller for quick runs; a multiple of 4 in
  // [4, 256]), weights seed.
  int network_width = 16;

  // Run control.
  uint64_t seed = 0;           // order, crops, homographies, initial weights
  int checkpoint_every = 500;  // iterations
  int validate_every = 2000;   // iterations (0: never)
  int log_every = 10;          // iterations between progress lines
  // Progress lines (every log_every iterations, each validation, a stop); empty: none.
  ProgressCallback progress;
  bool resume = false;           // continue output_dir/checkpoint.safetensors
  int workers = 2;               // decoding threads of the batch scheduler, in [1, 256]
  int queue_capacity = 2;        // prefetched batches, in [1, 64]
  bool skip_bad_images = false;  // skip undecodable images instead of stopping
  // Validation benchmark: image size of the generated sequences, keypoints per image, and the
  // number of fixed crops per photo for the validation loss (sides in [32, 8192], keypoints in
  // [1, 1e6], crops in [1, 1000]). Do not shape the trajectory.
  int val_image_width = 640;
  int val_image_height = 480;
  int val_num_keypoints = 2048;
  int val_crops_per_image = 2;
  DeviceOptions device;

  // ps + floor(4 d) when border < 0, else border.
  int EffectiveBorder() const;
  // The canonical JSON of every option that shapes the trajectory (a resume must match it).
  std::string TrajectoryConfig() const;
  // Returns false and fills *error ("Invalid TrainingOptions::crop_size = 500. Violated
  // constraint: crop_size is a multiple of 16") when an option is invalid.
  bool Check(std::string* error) const;
};

struct TrainingSummary {
  long long first_iteration = 0;  // completed before this run (resume)
  long long iteration = 0;        // completed at exit
  bool interrupted = false;
  double final_loss = 0;
  double seconds = 0;
  double iterations_per_second = 0;
  double data_wait_seconds = 0;  // time the training loop waited for batches
  double best_metric = 0;
  long long best_iteration = -1;
  std::string checkpoint;  // last checkpoint written
  // Data-parallel runs (mpirun -np R, docs/training.md): this process's rank of `ranks`, and the
  // bytes it sent per iteration (BatchNorm partials, counts, gradients, loss).
  int rank = 0, ranks = 1;
  double bytes_sent_per_step = 0;
  std::string Summary() const;
};

// The homography half of validation: makes the held-out benchmark and scores a detector on it.
// It is evaluation code, so the evaluation library supplies it (ness::MakeHomographyValidation,
// ness/eval/training_validation.hpp) and `ness train` passes it to Train.
struct HomographyValidation {
  // Writes an HPatches-format benchmark of the photos in photos_dir into bench_dir.
  std::function<void(const std::string& photos_dir, const std::string& bench_dir)> make_benchmark;
  // H-mAA by split ("all", "illumination", "viewpoint") on the benchmark in bench_dir of a
  // detector name ("ness-st" with a model file, "shi-tomasi" with "").
  std::function<std::map<std::string, double>(
      const std::string& bench_dir, const std::string& detector, const std::string& model)>
      score;
};

// Runs (or resumes) training. stop_requested is polled after every iteration (the CLI's
// SIGINT/SIGTERM flag); when it returns true, a checkpoint is written and Train returns.
// validation: needed when options validate (a val_list and validate_every > 0).
// Throws InvalidArgument (options, a validation list without validation), IoError (data,
// checkpoints), DeviceError.
TrainingSummary Train(const TrainingOptions& options,
                      const std::function<bool()>& stop_requested = nullptr,
                      const HomographyValidation& validation = {});

}  // namespace ness
