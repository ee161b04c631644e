// SPDX-License-Identifier: MIT
// `ness eval homography`: the HPatches protocol on a folder in HPatches layout or a pair list,
// for one detector with the shared descriptor; `--tune` sweeps ratio then threshold on the given
// (validation) pairs and writes the chosen values, which `--params` feeds to the test run.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>

#include "ness/error.hpp"
#include "ness/eval/eval_result.hpp"
#include "ness/eval/homography_eval.hpp"

#include "base/io/atomic_file.hpp"
#include "cli/commands.hpp"
#include "cli/progress.hpp"

namespace ness::cli {
namespace {

struct Args {
  std::string root, pairs, output, params, dataset;
  bool tune = false, quiet = false;
  double ratio = -1, threshold = -1;
  ScoreThresholdArg score_threshold;
  HomographyEvalOptions eval;
};

void Run(Args& a) {
  if (a.ratio >= 0) a.eval.ratio = a.ratio;
  if (a.threshold >= 0) a.eval.ransac.threshold = a.threshold;
  if (!a.params.empty()) {
    const TunedParams p = ReadTunedParams(a.params);
    if (a.ratio < 0) a.eval.ratio = p.ratio;
    if (a.threshold < 0) a.eval.ransac.threshold = p.threshold_px;
  }
  a.eval.progress = StderrProgress(a.quiet);
  ApplyFeatureArgs(a.score_threshold, &a.eval.features);
  const auto pairs =
      a.pairs.empty() ? ScanHPatchesFolder(a.root) : ReadHomographyPairList(a.pairs, a.root);
  a.eval.dataset = a.dataset;
  if (a.dataset.empty()) {
    const std::string base = a.pairs.empty() ? a.root : a.pairs;
    a.eval.dataset = std::filesystem::path(base).filename().replace_extension("").string();
  }
  std::fprintf(stderr,
               "[ness eval] homography: %zu pairs, detector %s, descriptor %s\n",
               pairs.size(),
               a.eval.features.detector.c_str(),
               a.eval.features.descriptor.c_str());
  if (a.tune) {
    TuningTrace trace;
    const auto tuned =
        TuneHomography(pairs, a.eval, DefaultRatioGrid(), DefaultThresholdGrid(), &trace);
    nlohmann::json j;
    j["method"] = a.eval.features.detector + "+" + a.eval.features.descriptor;
    j["dataset"] = a.eval.dataset;
    j["objective"] = "h_maa";
    j["lowe_ratio"] = tuned.ratio;
    j["inlier_threshold_px"] = tuned.ransac.threshold;
    j["best_h_maa"] = trace.best_maa;
    j["ratio_grid"] = trace.ratio_grid;
    j["ratio_h_maa"] = trace.ratio_maa;
    j["threshold_grid"] = trace.threshold_grid;
    j["threshold_h_maa"] = trace.threshold_maa;
    io::WriteFileAtomic(a.output, j.dump(2) + "\n");
    std::printf("tuned %s: lowe_ratio %.2f, inlier_threshold_px %.1f (H-mAA %.4f) -> %s\n",
                j["method"].get<std::string>().c_str(),
                tuned.ratio,
                tuned.ransac.threshold,
                trace.best_maa,
                a.output.c_str());
    return;
  }
  const EvalResult r = EvaluateHomography(pairs, a.eval);
  WriteEvalResult(a.output, r);
  const auto& m = r.summaries.at("h_maa");
  auto get = [&](const char* k) { return m.count(k) ? m.at(k) : std::nan(""); };
  std::printf(
      "%s on %s: %d pairs, %d failures, H-mAA all %.4f illumination %.4f viewpoint "
      "%.4f, MMA@3 %.4f, rep@3 %.4f, LE %.3f px, %.1f s -> %s\n",
      r.method.c_str(),
      r.dataset.c_str(),
      r.num_pairs,
      r.num_failures,
      get("all"),
      get("illumination"),
      get("viewpoint"),
      r.curves.at("mma").values.at("all")[2],
      r.curves.at("repeatability").values.at("all")[2],
      r.summaries.at("localization_error").at("all"),
      r.timing.at("total_s"),
      a.output.c_str());
}

}  // namespace

void RegisterEvalHomographyCommand(CLI::App& app) {
  auto a = std::make_shared<Args>();
  CLI::App* c = AddEvalSubcommand(
      app,
      "homography",
      "HPatches protocol: MMA, repeatability, localisation error, homography accuracy and mAA");
  c->add_option("--root", a->root, "dataset root (HPatches layout, or the base of --pairs paths)")
      ->required();
  c->add_option("--pairs",
                a->pairs,
                "pair list CSV (,scene_name,image1,image2,h1,h2), e.g. "
                "data_lists/hpatches/test_pairs.csv; default: every sequence under --root");
  AddFeatureOptions(c,
                    &a->eval.features,
                    &a->score_threshold,
                    "detector name",
                    "shared descriptor: rootsift (default), sift, orb, brisk",
                    true);
  c->add_option("--subpixel",
                a->eval.features.subpixel,
                "ours: sub-pixel step newton (default), newton-authors, tensor or none");
  c->add_option("--ratio", a->ratio, "Lowe ratio for the homography (default 0.99)");
  c->add_option("--threshold", a->threshold, "RANSAC inlier threshold, px (default 5.4)");
  c->add_option("--le-threshold",
                a->eval.localization_threshold,
                "localisation error: a keypoint is re-detected when its nearest image-2 keypoint "
                "is within this many px of its true warp (default 3)");
  c->add_option("--params", a->params, "tuned parameters JSON written by --tune");
  c->add_flag("--tune",
              a->tune,
              "sweep the Lowe ratio, then the threshold, on these (validation) pairs; --output "
              "receives the chosen values");
  c->add_option("--cache", a->eval.cache_path, "HDF5 feature cache (resumes when present)");
  c->add_option("--threads", a->eval.num_threads, "worker threads (0 = all cores)");
  c->add_option("--dataset", a->dataset, "dataset name for the result (default: from paths)");
  c->add_flag("--quiet", a->quiet, "no progress on stderr");
  c->add_option("--output", a->output, "result JSON (or tuned parameters with --tune)")->required();
  AddDeviceOptions(c, &a->eval.features.device);
  c->callback([a] { Run(*a); });
}

}  // namespace ness::cli
