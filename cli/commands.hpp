// SPDX-License-Identifier: MIT
// The subcommands of `ness`. Each Register* adds one CLI11 subcommand whose callback does the
// work and throws ness::Error on failure; main() turns that into a message and exit code 1.
#pragma once

#include <CLI/CLI.hpp>
#include <string>

#include "ness/device.hpp"
#include "ness/error.hpp"
#include "ness/eval/eval_features.hpp"

namespace ness::cli {

// Thrown by a command that ends with its own exit status (an interrupted run: 128 + the signal
// number, as shells report it) after saying why: main() prints "ness: <message>" and returns
// status().
class CommandExit : public Error {
 public:
  CommandExit(const std::string& message, int status) : Error(message), status_(status) {}
  int status() const { return status_; }

 private:
  int status_;
};

// Adds --device and --kernel-dir to a subcommand, filling `options`.
void AddDeviceOptions(CLI::App* command, DeviceOptions* options);

// The subcommand `name` of `parent`, created on first use: lets several files add their own
// subcommands under one group (`ness eval homography` / `ness eval pose`, `ness make-benchmark`).
CLI::App* GetOrAddGroup(CLI::App& parent, const std::string& name, const std::string& help);

// The subcommand `name` of the `ness eval` group (the group is created on first use).
CLI::App* AddEvalSubcommand(CLI::App& app, const std::string& name, const std::string& help);

// ness-st without --model: *model = ness::DefaultModelPath() (the shipped model). Other
// detectors, or a model already given: unchanged.
void DefaultModelFor(const std::string& detector, std::string* model);

// --score-threshold S of `ness extract` and `ness eval`: what it sets depends on the detector.
struct ScoreThresholdArg {
  bool given = false;
  float value = 0.0f;
};
// Adds --score-threshold to a subcommand, filling *arg.
void AddScoreThresholdOption(CLI::App* command, ScoreThresholdArg* arg);
// A given value goes to *saliency_threshold for ss-st / rs-st (DetectorOptions::
// stability_saliency_threshold, default 0.003) and to *score_threshold (the base-score floor,
// default 0) for the others; not given: both keep their defaults.
// ss-st / rs-st: *stability_saliency; ness-st: *ness_saliency; other detectors: *score_threshold.
void ApplyScoreThreshold(const std::string& detector,
                         const ScoreThresholdArg& arg,
                         float* score_threshold,
                         float* stability_saliency,
                         float* ness_saliency);

// The feature options of `ness eval homography / pose / sfm`, filling *features: --detector
// (required), --num-keypoints, --descriptor, --patch-size (when `with_patch_size`), --model and
// --score-threshold (*threshold). The help of --detector and --descriptor is the command's.
void AddFeatureOptions(CLI::App* command,
                       FeatureOptions* features,
                       ScoreThresholdArg* threshold,
                       const std::string& detector_help,
                       const std::string& descriptor_help,
                       bool with_patch_size);
// ApplyScoreThreshold on *features, then DefaultModelFor.
void ApplyFeatureArgs(const ScoreThresholdArg& threshold, FeatureOptions* features);

// Throws InvalidArgument "<option> = <value> is out of range [lo, hi]" unless lo <= value <= hi
// (NaN is out of every range). The ranges are stated in each option's --help text.
void RequireRange(const std::string& option, double value, double lo, double hi);

// The values of a tuned-parameters JSON (`--tune` output): {"lowe_ratio": r, "inlier_threshold_px":
// t, ...}. Throws IoError naming the file when it is missing, malformed or out of range.
struct TunedParams {
  double ratio = 0;
  double threshold_px = 0;
};
TunedParams ReadTunedParams(const std::string& path);

void RegisterDevicesCommand(CLI::App& app);
void RegisterSelfCheckCommand(CLI::App& app);
void RegisterExtractCommand(CLI::App& app);
// `ness match` (cli/match_command.cpp).
void RegisterMatchCommand(CLI::App& app);
// `ness merge` (cli/merge_command.cpp).
void RegisterMergeCommand(CLI::App& app);
void RegisterTrainCommand(CLI::App& app);
// `ness eval homography`, `ness make-benchmark homography`, `ness report` (cli/eval_homography.cpp,
// cli/make_benchmark_homography.cpp, cli/report_command.cpp).
void RegisterEvalHomographyCommand(CLI::App& app);
void RegisterMakeBenchmarkHomographyCommand(CLI::App& app);
void RegisterReportCommand(CLI::App& app);
// `ness eval pose` (adds the `eval` group when absent).
void RegisterEvalPoseCommand(CLI::App& app);
// `ness make-benchmark pose` (adds the `make-benchmark` group when absent).
void RegisterMakeBenchmarkPoseCommand(CLI::App& app);
// `ness eval sfm` and `ness make-benchmark sfm` (cli/eval_sfm_command.cpp,
// cli/make_benchmark_sfm_command.cpp).
void RegisterEvalSfmCommand(CLI::App& app);
void RegisterMakeBenchmarkSfmCommand(CLI::App& app);
// `ness eval model` (cli/eval_model_command.cpp).
void RegisterEvalModelCommand(CLI::App& app);
// `ness tune` (cli/tune_command.cpp).
void RegisterTuneCommand(CLI::App& app);
void RegisterMakeListsCommand(CLI::App& app);

}  // namespace ness::cli
