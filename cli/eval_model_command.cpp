// SPDX-License-Identifier: MIT
// `ness eval model`: predicted NeSS against measured lambda on held-out images (see
// ness/eval/model_analysis.hpp); prints the correlations and writes them as JSON.
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>

#include "ness/error.hpp"
#include "ness/eval/eval_result.hpp"
#include "ness/eval/model_analysis.hpp"
#include "ness/image_input.hpp"

#include "base/io/atomic_file.hpp"
#include "cli/commands.hpp"

namespace ness::cli {
namespace {

struct Args {
  std::vector<std::string> inputs;
  std::string root, output;
  ModelAnalysisOptions analysis;
};

nlohmann::json ToJson(const CorrelationGroup& g) {
  return {{"count", g.count},
          {"spearman", g.spearman},
          {"pearson_log", g.pearson_log},
          {"mean_ness", g.mean_ness},
          {"mean_lambda", g.mean_lambda}};
}

void Run(Args& a) {
  DefaultModelFor("ness-st", &a.analysis.model);
  ImageEnumerationOptions eo;
  eo.root = a.root;
  std::vector<std::string> paths;
  for (const auto& e : EnumerateImages(a.inputs, eo)) {
    if (!e.error.empty()) throw IoError(e.error);
    paths.push_back(e.path);
  }
  const ModelAnalysis m = AnalyseModel(paths, a.analysis);
  nlohmann::json j = {{"model", a.analysis.model},
                      {"num_images", m.num_images},
                      {"shi_threshold", a.analysis.shi_threshold},
                      {"num_keypoints", a.analysis.num_keypoints},
                      {"all", ToJson(m.all)},
                      {"salient", ToJson(m.salient)},
                      {"weak", ToJson(m.weak)},
                      {"ness_st_weak_fraction", m.ness_st_weak_fraction},
                      {"shi_tomasi_weak_fraction", m.shi_tomasi_weak_fraction}};
  io::WriteFileAtomic(a.output, j.dump(2) + "\n");
  std::printf("%d images; NeSS vs lambda, Spearman (Pearson of logs), candidates:\n", m.num_images);
  for (const auto& [name, g] : {std::make_pair("all", m.all),
                                std::make_pair("S > t_Shi", m.salient),
                                std::make_pair("S <= t_Shi", m.weak)}) {
    std::printf("  %-10s %7d  %.3f (%.3f)  mean NeSS %.2f  mean lambda %.2f\n",
                name,
                g.count,
                g.spearman,
                g.pearson_log,
                g.mean_ness,
                g.mean_lambda);
  }
  std::printf("top %d below t_Shi: NeSS-ST %.3f, Shi-Tomasi %.3f -> %s\n",
              a.analysis.num_keypoints,
              m.ness_st_weak_fraction,
              m.shi_tomasi_weak_fraction,
              a.output.c_str());
}

}  // namespace

void RegisterEvalModelCommand(CLI::App& app) {
  auto a = std::make_shared<Args>();
  CLI::App* c = AddEvalSubcommand(
      app, "model", "Predicted NeSS against measured lambda on every candidate of held-out images");
  c->add_option("inputs", a->inputs, "images, folders or list files")->required();
  c->add_option("--root", a->root, "root of list-file paths");
  c->add_option("--model", a->analysis.model, "NeSS model (default the shipped model)");
  c->add_option("--num-keypoints", a->analysis.num_keypoints, "k of the selection (2048)");
  c->add_option("--t-shi", a->analysis.shi_threshold, "saliency split (default 0.005)");
  c->add_option("--homographies",
                a->analysis.stability.num_homographies,
                "m of the measured lambda (default 100)");
  c->add_option("--output", a->output, "result JSON")->required();
  AddDeviceOptions(c, &a->analysis.device);
  c->callback([a] { Run(*a); });
}

}  // namespace ness::cli
