// SPDX-License-Identifier: MIT
// Helpers shared by several commands: subcommand groups (`ness eval ...`, `ness make-benchmark
// ...`), the default NeSS-ST model, the feature options, --score-threshold and range checks of
// numeric options.
#include <cstdio>

#include "ness/error.hpp"
#include "ness/ness_model.hpp"

#include "cli/commands.hpp"

namespace ness::cli {

CLI::App* GetOrAddGroup(CLI::App& parent, const std::string& name, const std::string& help) {
  for (CLI::App* sub : parent.get_subcommands([](CLI::App*) { return true; })) {
    if (sub->get_name() == name) return sub;
  }
  CLI::App* group = parent.add_subcommand(name, help);
  group->require_subcommand(1);
  return group;
}

CLI::App* AddEvalSubcommand(CLI::App& app, const std::string& name, const std::string& help) {
  return GetOrAddGroup(app, "eval", "Evaluate detectors with the paper's protocols")
      ->add_subcommand(name, help);
}

void DefaultModelFor(const std::string& detector, std::string* model) {
  if (detector == "ness-st" && model->empty()) *model = DefaultModelPath();
}

void AddScoreThresholdOption(CLI::App* command, ScoreThresholdArg* arg) {
  command->add_option_function<float>(
      "--score-threshold",
      [arg](float v) {
        arg->given = true;
        arg->value = v;
      },
      "ss-st / rs-st: saliency threshold on the Shi-Tomasi score S (candidates above it are "
      "ranked first, the others fill up to k; default 0.003). ness-st: the same two groups "
      "(default 0: one group, the authors' ranking). Other detectors of ours: "
      "minimum base score S of a candidate (exclusive; default 0)");
}

void ApplyScoreThreshold(const std::string& detector,
                         const ScoreThresholdArg& arg,
                         float* score_threshold,
                         float* stability_saliency,
                         float* ness_saliency) {
  if (!arg.given) return;
  if (detector == "ness-st") {
    *ness_saliency = arg.value;
  } else if (detector == "ss-st" || detector == "rs-st") {
    *stability_saliency = arg.value;
  } else {
    *score_threshold = arg.value;
  }
}

void AddFeatureOptions(CLI::App* command,
                       FeatureOptions* features,
                       ScoreThresholdArg* threshold,
                       const std::string& detector_help,
                       const std::string& descriptor_help,
                       bool with_patch_size) {
  command->add_option("--detector", features->detector, detector_help)->required();
  command->add_option("--num-keypoints", features->num_keypoints, "top-k keypoints (2048)");
  command->add_option("--descriptor", features->descriptor, descriptor_help);
  if (with_patch_size) {
    command->add_option(
        "--patch-size",
        features->patch_size,
        "descriptor support size in px (cv::KeyPoint::size), in (0, 1024] (default 12)");
  }
  command->add_option("--model", features->model, "NeSS-ST model file (default the shipped model)");
  AddScoreThresholdOption(command, threshold);
}

void ApplyFeatureArgs(const ScoreThresholdArg& threshold, FeatureOptions* features) {
  ApplyScoreThreshold(features->detector,
                      threshold,
                      &features->score_threshold,
                      &features->stability_saliency_threshold,
                      &features->ness_saliency_threshold);
  DefaultModelFor(features->detector, &features->model);
}

void RequireRange(const std::string& option, double value, double lo, double hi) {
  if (value >= lo && value <= hi) return;
  char buf[160];
  std::snprintf(buf, sizeof buf, " = %.10g is out of range [%.10g, %.10g]", value, lo, hi);
  throw InvalidArgument(option + buf);
}

}  // namespace ness::cli
