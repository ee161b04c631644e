// SPDX-License-Identifier: MIT
// `ness eval pose`: relative-pose mAA of one detector on a pair list (SuperGlue pairs text, or
// the IMC-PT / MegaDepth / ScanNet CSV lists). The options and their defaults; the protocol is
// EvaluatePoseProtocol / TunePoseProtocol (ness/eval/pose_protocol.hpp).
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>

#include "ness/error.hpp"
#include "ness/eval/eval_result.hpp"
#include "ness/eval/pose_protocol.hpp"

#include "base/io/atomic_file.hpp"
#include "cli/commands.hpp"
#include "cli/progress.hpp"

namespace ness::cli {
namespace {

struct EvalPoseArgs {
  std::string pairs, root, layout = "auto", estimator = "fundamental", output, method, dataset;
  std::string usac = "magsac", cache, params;
  bool quiet = false, tune = false;
  FeatureOptions features;
  ScoreThresholdArg score_threshold;
  double ratio = -1, threshold = -1, pixel_offset = -1;
  int max_iterations = -1, threads = 0, limit = 0;
};

// --tune: writes the chosen ratio and threshold (and the sweeps) for --params.
void WriteTuned(const EvalPoseArgs& a, const PoseProtocolTuning& t) {
  nlohmann::json j;
  j["method"] = t.method;
  j["dataset"] = t.dataset;
  j["protocol"] = "pose";
  j["estimator"] = a.estimator;
  j["objective"] = "r_maa+t_maa";
  j["num_pairs"] = t.num_pairs;
  j["lowe_ratio"] = t.trace.best_ratio;
  j["inlier_threshold_px"] = t.trace.best_threshold;
  j["best_r_maa"] = t.trace.best_r_maa;
  j["best_t_maa"] = t.trace.best_t_maa;
  j["ratio_grid"] = t.trace.ratio_grid;
  j["ratio_r_maa"] = t.trace.ratio_r_maa;
  j["ratio_t_maa"] = t.trace.ratio_t_maa;
  j["threshold_grid"] = t.trace.threshold_grid;
  j["threshold_r_maa"] = t.trace.threshold_r_maa;
  j["threshold_t_maa"] = t.trace.threshold_t_maa;
  io::WriteFileAtomic(a.output, j.dump(2) + "\n");
  std::printf(
      "tuned %s: lowe_ratio %.2f, inlier_threshold_px %.2f (R-mAA %.4f, t-mAA %.4f) -> %s\n",
      t.method.c_str(),
      t.tuned.match.ratio,
      t.trace.best_threshold,
      t.trace.best_r_maa,
      t.trace.best_t_maa,
      a.output.c_str());
}

void RunEvalPose(const EvalPoseArgs& a) {
  PoseProtocolOptions po;
  PoseEvalOptions& opt = po.eval;
  opt.estimator = ParsePoseEstimator(a.estimator);
  const bool essential = opt.estimator == PoseEstimator::kEssential;
  // The defaults of docs/evaluation.md sections 5.2 and 7.2 (NeSS-ST tuned values): IMC-PT F 0.99 /
  // 0.6 px, ScanNet E 0.90 / 2.2 px.
  opt.match.ratio = a.ratio > 0 ? a.ratio : (essential ? 0.90 : 0.99);
  opt.fundamental.threshold_px = a.threshold > 0 ? a.threshold : 0.6;
  opt.essential.threshold_px = a.threshold > 0 ? a.threshold : 2.2;
  if (!a.params.empty()) {  // explicit --ratio / --threshold win over the tuned file
    const TunedParams p = ReadTunedParams(a.params);
    if (a.ratio <= 0) opt.match.ratio = p.ratio;
    if (a.threshold <= 0) {
      opt.fundamental.threshold_px = p.threshold_px;
      opt.essential.threshold_px = p.threshold_px;
    }
  }
  opt.fundamental.preset = ParseUsacPreset(a.usac);
  if (a.max_iterations > 0) {
    opt.fundamental.max_iterations = a.max_iterations;
    opt.essential.max_iterations = a.max_iterations;
  }
  po.layout = ParsePoseLayout(a.layout);
  po.pixel_offset = a.pixel_offset;
  po.features = a.features;
  ApplyFeatureArgs(a.score_threshold, &po.features);
  po.pairs = a.pairs;
  po.root = a.root;
  po.cache = a.cache;
  po.num_threads = a.threads;
  po.limit = a.limit;
  po.method = a.method;
  po.dataset = a.dataset;
  po.progress = StderrProgress(a.quiet);
  if (a.tune) {
    WriteTuned(a, TunePoseProtocol(po));
    return;
  }
  const EvalResult r = EvaluatePoseProtocol(po);
  WriteEvalResult(a.output, r);
  std::printf("%s on %s: R-mAA %.4f  t-mAA %.4f  failures %d/%d  (%.3f s/image extract)\n",
              r.method.c_str(),
              r.dataset.c_str(),
              r.summaries.at("r_maa").at("all"),
              r.summaries.at("t_maa").at("all"),
              r.num_failures,
              r.num_pairs,
              r.timing.at("extract_per_image"));
}

}  // namespace

void RegisterEvalPoseCommand(CLI::App& app) {
  auto a = std::make_shared<EvalPoseArgs>();
  CLI::App* c =
      AddEvalSubcommand(app, "pose", "Relative-pose mAA on a pair list with ground truth");
  c->add_option("--pairs", a->pairs, "pairs text file or IMC-PT/MegaDepth/ScanNet CSV list")
      ->required();
  c->add_option("--root", a->root, "dataset root for relative paths (default: the list's folder)");
  c->add_option("--layout", a->layout, "auto, pairs, imcpt, megadepth, scannet (default: auto)");
  c->add_option("--estimator", a->estimator, "fundamental (OpenCV USAC) or essential (OpenGV)");
  AddFeatureOptions(c,
                    &a->features,
                    &a->score_threshold,
                    "detector name",
                    "descriptor (default rootsift)",
                    false);
  c->add_option("--ratio", a->ratio, "Lowe ratio (default 0.99 fundamental, 0.90 essential)");
  c->add_option("--threshold", a->threshold, "inlier threshold px (default 0.6 F, 2.2 E)");
  c->add_option("--usac", a->usac, "USAC preset for F: default, accurate, magsac (default magsac)");
  c->add_option(
      "--max-iterations", a->max_iterations, "RANSAC iterations (default 200000 F, 10000 E)");
  c->add_option("--pixel-offset",
                a->pixel_offset,
                "added to OpenCV-convention points before estimation (default 0 for pairs text, "
                "0.5 for the CSV layouts)");
  c->add_option("--threads", a->threads, "worker threads (default: all cores)");
  c->add_option("--cache", a->cache, "HDF5 feature cache (resumes when present)");
  c->add_flag("--tune",
              a->tune,
              "sweep the Lowe ratio, then the inlier threshold (docs/evaluation.md section 8), on "
              "these (validation) "
              "pairs, objective R-mAA + t-mAA; --output receives the chosen values");
  c->add_option("--params", a->params, "tuned parameters JSON written by --tune");
  c->add_flag("--quiet", a->quiet, "no progress on stderr");
  c->add_option("--limit", a->limit, "evaluate only the first N pairs");
  c->add_option("--method", a->method, "method name in the result (default detector+descriptor)");
  c->add_option("--dataset", a->dataset, "dataset name in the result (default: list file stem)");
  c->add_option("--output", a->output, "result JSON (or tuned parameters with --tune)")->required();
  AddDeviceOptions(c, &a->features.device);
  c->callback([a] { RunEvalPose(*a); });
}

}  // namespace ness::cli
