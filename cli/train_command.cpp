// SPDX-License-Identifier: MIT
// `ness train`: every TrainingOptions field as an option with the paper's defaults; SIGINT and
// SIGTERM set a flag that the training loop polls, so it checkpoints and stops; the command then
// says so and exits with 128 + the signal (130 for SIGINT), never 0.
#include <csignal>
#include <cstdio>
#include <memory>
#include <string>

#include "ness/error.hpp"
#include "ness/eval/training_validation.hpp"
#include "ness/training.hpp"

#include "base/util/check_options.hpp"
#include "cli/commands.hpp"
#include "cli/progress.hpp"

namespace ness::cli {
namespace {

volatile std::sig_atomic_t g_stop_signal = 0;
void OnStopSignal(int signal) { g_stop_signal = signal; }

struct TrainArgs {
  TrainingOptions options;
  std::string base_detector = "shi-tomasi";
  std::string target = "stability";
};

}  // namespace

void RegisterTrainCommand(CLI::App& app) {
  auto args = std::make_shared<TrainArgs>();
  TrainingOptions& o = args->options;
  CLI::App* c = app.add_subcommand(
      "train", "Train the NeSS regressor from images (docs/algorithm.md section 7)");
  c->add_option("--train-list", o.train_list, "training images: data_lists/ file or folder")
      ->required();
  c->add_option("--val-list", o.val_list, "held-out validation images (list or folder)");
  c->add_option("--data-root", o.data_root, "root for relative paths in the lists");
  c->add_option("--output", o.output_dir, "output dir: checkpoints, best model, log.jsonl")
      ->required();
  c->add_option("--crop", o.crop_size, "random crop size, a multiple of 16 in [16, 4096]")
      ->capture_default_str();
  c->add_option("--batch", o.batch_size, "images per batch, in [1, 1024] (crop^2 x batch <= 2^26)")
      ->capture_default_str();
  c->add_option("--iterations", o.iterations, "total iterations")->capture_default_str();
  c->add_option("--lr", o.learning_rate, "Adam learning rate")->capture_default_str();
  c->add_option("--keypoints", o.num_keypoints, "n: keypoints per image")->capture_default_str();
  c->add_option("--homographies", o.num_homographies, "m: homographies per iteration")
      ->capture_default_str();
  c->add_option("--scale-factor", o.scale_factor, "d: homography scale factor")
      ->capture_default_str();
  c->add_option("--nms", o.nms_size, "NMS window on the base score")->capture_default_str();
  c->add_option("--t-shi", o.shi_threshold, "t_Shi: mask s_i > t_Shi")->capture_default_str();
  c->add_option("--border", o.border, "selection border (-1: ps + floor(4 d) = 27)")
      ->capture_default_str();
  c->add_option("--min-ness", o.min_ness, "NeSS clamp, lower")->capture_default_str();
  c->add_option("--max-ness", o.max_ness, "NeSS clamp, upper")->capture_default_str();
  c->add_option("--base-detector",
                args->base_detector,
                "shi-tomasi (NeSS-ST), harris, doh, log (NeSS-Harris, -DoH, -LoG)")
      ->capture_default_str();
  c->add_option("--target", args->target, "stability (NeSS) or repeatability (NeRS)")
      ->capture_default_str();
  c->add_option("--weak-weight",
                o.weak_weight,
                "loss weight of candidates with s <= t_Shi, in [0, 1] (0: the paper's mask)")
      ->capture_default_str();
  c->add_option("--photometric", o.photometric, "photometric augmentation strength in [0, 1]")
      ->capture_default_str();
  c->add_option("--init-model", o.init_model, "start from this model's weights (fine-tuning)");
  c->add_option("--width", o.network_width, "U-Net base width (paper 16)")->capture_default_str();
  c->add_option("--seed", o.seed, "seed: order, crops, homographies, weights")
      ->capture_default_str();
  c->add_option("--checkpoint-every", o.checkpoint_every, "iterations between checkpoints")
      ->capture_default_str();
  c->add_option("--validate-every", o.validate_every, "iterations between validations (0 off)")
      ->capture_default_str();
  c->add_option("--log-every", o.log_every, "iterations between progress lines")
      ->capture_default_str();
  c->add_flag("--resume", o.resume, "continue from <output>/checkpoint.safetensors");
  c->add_option("--workers", o.workers, "image decoding threads")->capture_default_str();
  c->add_option("--queue", o.queue_capacity, "prefetched batches")->capture_default_str();
  c->add_flag("--skip-bad-images", o.skip_bad_images, "skip undecodable images");
  c->add_option("--val-width", o.val_image_width, "validation benchmark image width")
      ->capture_default_str();
  c->add_option("--val-height", o.val_image_height, "validation benchmark image height")
      ->capture_default_str();
  c->add_option("--val-keypoints", o.val_num_keypoints, "keypoints per validation image")
      ->capture_default_str();
  c->add_option("--val-crops", o.val_crops_per_image, "validation loss crops per photo")
      ->capture_default_str();
  AddDeviceOptions(c, &o.device);
  c->callback([args] {
    args->options.base_detector = ParseDetectorKind(args->base_detector);
    args->options.target = ParseTrainingTarget(args->target);
    args->options.progress = StderrProgress(false);
    util::ThrowIfInvalid(args->options);
    struct sigaction sa {};
    sa.sa_handler = OnStopSignal;
    sigaction(SIGINT, &sa, nullptr);
    sigaction(SIGTERM, &sa, nullptr);
    const TrainingSummary s = Train(
        args->options, [] { return g_stop_signal != 0; }, MakeHomographyValidation(args->options));
    if (s.rank == 0) std::printf("%s", s.Summary().c_str());
    std::fflush(stdout);
    if (s.interrupted) {
      const int signal = g_stop_signal != 0 ? static_cast<int>(g_stop_signal) : SIGINT;
      throw CommandExit(std::string("interrupted by ") +
                            (signal == SIGTERM ? "SIGTERM" : "SIGINT") + " after iteration " +
                            std::to_string(s.iteration) + "; the checkpoint " + s.checkpoint +
                            " holds it: continue with --resume",
                        128 + signal);
    }
  });
}

}  // namespace ness::cli
