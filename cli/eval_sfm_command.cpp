// SPDX-License-Identifier: MIT
// `ness eval sfm`: COLMAP reconstructions from one detector's features (or COLMAP's own SIFT,
// `--detector colmap-sift`) on one scene or a folder of scenes, scored against reference poses.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>

#include "ness/eval/sfm_eval.hpp"

#include "cli/commands.hpp"
#include "cli/progress.hpp"

namespace ness::cli {
namespace {

struct Args {
  std::string root, output;
  bool quiet = false;
  ScoreThresholdArg score_threshold;
  SfmEvalOptions eval;
};

void Run(Args& a) {
  ApplyFeatureArgs(a.score_threshold, &a.eval.features);
  if (a.eval.work_dir.empty()) a.eval.work_dir = a.output + ".work";
  a.eval.progress = StderrProgress(a.quiet, "[ness eval sfm] ");
  const EvalResult r = EvaluateSfm(a.root, a.eval);
  WriteEvalResult(a.output, r);
  auto get = [&](const char* key) {
    auto it = r.summaries.find(key);
    if (it == r.summaries.end() || !it->second.count("all")) return std::nan("");
    return it->second.at("all");
  };
  std::printf(
      "%s on %s: %d scenes, %d without a model, registered %.3f, %.0f points, track %.2f, "
      "reprojection error median %.3f px (mean %.3f), rotation error median %.3f deg, centre "
      "error median %.4f of the path (max %.4f) -> %s\n",
      r.method.c_str(),
      r.dataset.c_str(),
      r.num_pairs,
      r.num_failures,
      get("registered_fraction"),
      get("points3d"),
      get("mean_track_length"),
      get("reprojection_error_median"),
      get("reprojection_error_mean"),
      get("rotation_error_median"),
      get("centre_error_rel_median"),
      get("centre_error_rel_max"),
      a.output.c_str());
}

}  // namespace

void RegisterEvalSfmCommand(CLI::App& app) {
  auto a = std::make_shared<Args>();
  CLI::App* c = AddEvalSubcommand(
      app,
      "sfm",
      "COLMAP reconstruction (import, exhaustive matching, mapping) scored against poses");
  c->add_option(
       "--root", a->root, "a scene (images/ + COLMAP text model in sparse/) or a folder of scenes")
      ->required();
  AddFeatureOptions(c,
                    &a->eval.features,
                    &a->score_threshold,
                    "detector name, or colmap-sift (COLMAP's own SIFT)",
                    "shared descriptor: rootsift (default) or sift",
                    true);
  c->add_option("--subpixel",
                a->eval.features.subpixel,
                "ours: sub-pixel step newton (default), newton-authors (their absolute gate), "
                "tensor or none");
  c->add_option("--colmap", a->eval.colmap, "the COLMAP program (default colmap, from PATH)");
  c->add_option("--work-dir",
                a->eval.work_dir,
                "databases, feature files, logs and models (default <output>.work)");
  c->add_option("--threads", a->eval.num_threads, "COLMAP threads (0 = all cores)");
  c->add_option("--max-ratio", a->eval.max_ratio, "COLMAP matcher Lowe ratio (default 0.8)");
  c->add_option(
      "--max-distance", a->eval.max_distance, "COLMAP matcher descriptor distance (default 0.7)");
  c->add_option("--seed", a->eval.random_seed, "COLMAP random seed (default 0)");
  c->add_option("--dataset", a->eval.dataset, "dataset name for the result (default: the root)");
  c->add_flag("--quiet", a->quiet, "no progress on stderr");
  c->add_option("--output", a->output, "result JSON")->required();
  AddDeviceOptions(c, &a->eval.features.device);
  c->callback([a] { Run(*a); });
}

}  // namespace ness::cli
