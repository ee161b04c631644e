// SPDX-License-Identifier: MIT
// `ness eval pose`: relative-pose mAA of one detector on a pair list (SuperGlue pairs text, or
// the IMC-PT / MegaDepth / ScanNet CSV lists): features per image in parallel threads, then
// matching + F (OpenCV USAC) or E (OpenGV) estimation per pair, also threaded; progress on
// stderr; a pair whose estimation fails or throws counts as 180 degrees.
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <thread>

#include "ness/error.hpp"
#include "ness/eval_features.hpp"
#include "ness/eval_result.hpp"
#include "ness/pose_eval.hpp"
#include "ness/pose_tune.hpp"

#include "base/io/atomic_file.hpp"
#include "cli/commands.hpp"

namespace ness::cli {
namespace {

namespace fs = std::filesystem;

struct EvalPoseArgs {
  std::string pairs, root, layout = "auto", estimator = "fundamental", output, method, dataset;
  std::string usac = "magsac", cache, params;
  bool quiet = false, tune = false;
  FeatureOptions features;
  ScoreThresholdArg score_threshold;
  double ratio = -1, threshold = -1, pixel_offset = -1;
  int max_iterations = -1, threads = 0, limit = 0;
};

double Now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// Runs fn(i) for i in [0, n) on `threads` workers, printing progress every ~2 s.
template <typename Fn>
void ParallelFor(size_t n, int threads, const char* what, bool progress, Fn&& fn) {
  std::atomic<size_t> next{0}, done{0};
  std::mutex error_mutex;
  std::string first_error;
  const double start = Now();
  auto worker = [&](int id) {
    try {
      auto state = fn.MakeState(id);
      for (size_t i; (i = next++) < n;) {
        fn(state, i);
        const size_t d = ++done;
        static std::atomic<double> last{0};
        const double now = Now();
        if (progress && (now - last.load() > 2.0 || d == n)) {
          last = now;
          std::fprintf(stderr, "\r%s %zu/%zu (%.1f s)", what, d, n, now - start);
          std::fflush(stderr);
        }
      }
    } catch (const std::exception& e) {
      std::lock_guard<std::mutex> lock(error_mutex);
      if (first_error.empty()) first_error = e.what();
      next = n;
    }
  };
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t) pool.emplace_back(worker, t);
  for (auto& t : pool) t.join();
  if (progress) std::fprintf(stderr, "\n");
  if (!first_error.empty()) throw Error(first_error);
}

// --tune: ratio, then threshold sweeps on these (validation) pairs; writes the chosen values.
void RunTune(const EvalPoseArgs& a,
             const std::vector<PosePair>& pairs,
             const std::map<std::pair<std::string, int>, size_t>& index,
             const std::vector<Features>& features,
             const PoseEvalOptions& opt,
             const std::string& method,
             const std::string& dataset,
             int threads) {
  std::vector<const Features*> f0, f1;
  for (const auto& p : pairs) {
    f0.push_back(&features[index.at({p.image0, p.rot0})]);
    f1.push_back(&features[index.at({p.image1, p.rot1})]);
  }
  PoseTuningOptions tuning;
  tuning.num_threads = threads;
  tuning.progress = !a.quiet;
  PoseTuningTrace trace;
  const PoseEvalOptions tuned = TunePose(pairs, f0, f1, opt, tuning, &trace);
  nlohmann::json j;
  j["method"] = method;
  j["dataset"] = dataset;
  j["protocol"] = "pose";
  j["estimator"] = a.estimator;
  j["objective"] = "r_maa+t_maa";
  j["num_pairs"] = pairs.size();
  j["lowe_ratio"] = trace.best_ratio;
  j["inlier_threshold_px"] = trace.best_threshold;
  j["best_r_maa"] = trace.best_r_maa;
  j["best_t_maa"] = trace.best_t_maa;
  j["ratio_grid"] = trace.ratio_grid;
  j["ratio_r_maa"] = trace.ratio_r_maa;
  j["ratio_t_maa"] = trace.ratio_t_maa;
  j["threshold_grid"] = trace.threshold_grid;
  j["threshold_r_maa"] = trace.threshold_r_maa;
  j["threshold_t_maa"] = trace.threshold_t_maa;
  io::WriteFileAtomic(a.output, j.dump(2) + "\n");
  std::printf(
      "tuned %s: lowe_ratio %.2f, inlier_threshold_px %.2f (R-mAA %.4f, t-mAA %.4f) -> %s\n",
      method.c_str(),
      tuned.match.ratio,
      trace.best_threshold,
      trace.best_r_maa,
      trace.best_t_maa,
      a.output.c_str());
}

void RunEvalPose(const EvalPoseArgs& a) {
  const double t_start = Now();
  PoseEvalOptions opt;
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
  PoseLayout layout = ParsePoseLayout(a.layout);
  if (layout == PoseLayout::kAuto) layout = DetectPoseLayout(a.pairs);
  opt.pixel_offset =
      a.pixel_offset >= 0 ? a.pixel_offset : (layout == PoseLayout::kPairsText ? 0.0 : 0.5);
  opt.match.num_threads = 1;  // pairs are parallel already
  FeatureOptions feature_options = a.features;
  DefaultModelFor(feature_options.detector, &feature_options.model);
  ApplyScoreThreshold(feature_options.detector,
                      a.score_threshold,
                      &feature_options.score_threshold,
                      &feature_options.stability_saliency_threshold,
                      &feature_options.ness_saliency_threshold);
  std::string error;
  if (!opt.Check(&error) || !feature_options.Check(&error)) throw InvalidArgument(error);

  std::vector<PosePair> pairs = LoadPosePairs(a.pairs, a.root, layout);
  if (a.limit > 0 && static_cast<int>(pairs.size()) > a.limit) pairs.resize(a.limit);
  if (pairs.empty()) throw IoError("pair list '" + a.pairs + "' holds no pairs");
  const std::string root = a.root.empty() ? fs::path(a.pairs).parent_path().string() : a.root;
  const int threads = a.threads > 0 ? a.threads : std::max(1u, std::thread::hardware_concurrency());

  // Unique (image, rotation) keys.
  std::map<std::pair<std::string, int>, size_t> index;
  std::vector<std::pair<std::string, int>> images;
  for (const auto& p : pairs) {
    for (auto key : {std::make_pair(p.image0, p.rot0), std::make_pair(p.image1, p.rot1)}) {
      if (index.emplace(key, images.size()).second) images.push_back(key);
    }
  }
  if (!a.quiet)
    std::fprintf(stderr,
                 "eval pose: %zu pairs, %zu images, %s, %s + %s, %d threads\n",
                 pairs.size(),
                 images.size(),
                 a.estimator.c_str(),
                 a.features.detector.c_str(),
                 a.features.descriptor.c_str(),
                 threads);

  std::vector<PoseImage> pose_images;
  for (const auto& [path, rot] : images) pose_images.push_back({path, rot});
  PoseFeatureOptions fo;
  fo.features = feature_options;
  fo.root = root;
  fo.cache_path = a.cache;
  fo.num_threads = threads;
  fo.progress = !a.quiet;
  const PoseFeatureSet fs_set = ExtractPoseFeatures(pose_images, fo);
  const std::vector<Features>& features = fs_set.features;
  const double extract_wall = fs_set.wall_seconds;
  const std::string method =
      a.method.empty() ? a.features.detector + "+" + a.features.descriptor : a.method;
  const std::string dataset = a.dataset.empty() ? fs::path(a.pairs).stem().string() : a.dataset;
  if (a.tune) {
    RunTune(a, pairs, index, features, opt, method, dataset, threads);
    return;
  }

  std::vector<PosePairResult> results(pairs.size());
  struct PairFn {
    const std::vector<PosePair>& pairs;
    const std::map<std::pair<std::string, int>, size_t>& index;
    const std::vector<Features>& features;
    const PoseEvalOptions& opt;
    std::vector<PosePairResult>& results;
    int MakeState(int) { return 0; }
    void operator()(int, size_t i) {
      const PosePair& p = pairs[i];
      results[i] = EvaluatePosePair(
          features[index.at({p.image0, p.rot0})], features[index.at({p.image1, p.rot1})], p, opt);
    }
  };
  const double t_pairs = Now();
  ParallelFor(
      pairs.size(), threads, "pairs", !a.quiet, PairFn{pairs, index, features, opt, results});
  const double pairs_wall = Now() - t_pairs;

  EvalResult r;
  r.method = method;
  r.dataset = dataset;
  SummarizePose(results, pairs, opt.max_threshold_deg, &r);
  r.text_parameters["estimator"] = a.estimator;
  r.text_parameters["layout"] = ToString(layout);
  r.text_parameters["detector"] = a.features.detector;
  r.text_parameters["descriptor"] = a.features.descriptor;
  r.numeric_parameters["num_keypoints"] = a.features.num_keypoints;
  r.numeric_parameters["patch_size"] = a.features.patch_size;
  r.numeric_parameters["score_threshold"] = feature_options.score_threshold;
  const DetectorSettings settings = feature_options.EffectiveSettings();
  r.numeric_parameters.insert(settings.numeric.begin(), settings.numeric.end());
  r.text_parameters.insert(settings.text.begin(), settings.text.end());
  r.numeric_parameters["ratio"] = opt.match.ratio;
  r.numeric_parameters["threshold_px"] =
      essential ? opt.essential.threshold_px : opt.fundamental.threshold_px;
  r.numeric_parameters["confidence"] =
      essential ? opt.essential.confidence : opt.fundamental.confidence;
  r.numeric_parameters["max_iterations"] =
      essential ? opt.essential.max_iterations : opt.fundamental.max_iterations;
  r.numeric_parameters["min_inliers"] =
      essential ? opt.essential.min_inliers : opt.fundamental.min_inliers;
  r.numeric_parameters["pixel_offset"] = opt.pixel_offset;
  if (!essential) r.text_parameters["usac"] = ToString(opt.fundamental.preset);
  double ex = 0, mt = 0, es = 0;
  for (double s : fs_set.extract_seconds) ex += s;
  for (const auto& pr : results) {
    mt += pr.match_seconds;
    es += pr.estimate_seconds;
  }
  r.timing["extract_per_image"] = fs_set.extracted > 0 ? ex / fs_set.extracted : 0.0;
  r.numeric_parameters["num_images"] = static_cast<double>(images.size());
  r.numeric_parameters["feature_cache_hits"] = fs_set.cache_hits;
  r.numeric_parameters["images_extracted"] = fs_set.extracted;
  r.timing["match_per_pair"] = mt / static_cast<double>(pairs.size());
  r.timing["estimate_per_pair"] = es / static_cast<double>(pairs.size());
  r.timing["extract_wall"] = extract_wall;
  r.timing["pairs_wall"] = pairs_wall;
  r.timing["total_s"] = Now() - t_start;  // list loading + features (cache hits are free) + pairs
  r.versions["opencv"] = CV_VERSION;
  WriteEvalResult(a.output, r);
  std::printf("%s on %s: R-mAA %.4f  t-mAA %.4f  failures %d/%d  (%.3f s/image extract)\n",
              r.method.c_str(),
              r.dataset.c_str(),
              r.summaries["r_maa"]["all"],
              r.summaries["t_maa"]["all"],
              r.num_failures,
              r.num_pairs,
              r.timing["extract_per_image"]);
}

}  // namespace

void RegisterEvalPoseCommand(CLI::App& app) {
  auto a = std::make_shared<EvalPoseArgs>();
  CLI::App* eval = GetOrAddGroup(app, "eval", "Evaluate detectors with the paper's protocols");
  CLI::App* c = eval->add_subcommand("pose", "Relative-pose mAA on a pair list with ground truth");
  c->add_option("--pairs", a->pairs, "pairs text file or IMC-PT/MegaDepth/ScanNet CSV list")
      ->required();
  c->add_option("--root", a->root, "dataset root for relative paths (default: the list's folder)");
  c->add_option("--layout", a->layout, "auto, pairs, imcpt, megadepth, scannet (default: auto)");
  c->add_option("--estimator", a->estimator, "fundamental (OpenCV USAC) or essential (OpenGV)");
  c->add_option("--detector", a->features.detector, "detector name")->required();
  c->add_option("--num-keypoints", a->features.num_keypoints, "top-k keypoints (default 2048)");
  c->add_option("--descriptor", a->features.descriptor, "descriptor (default rootsift)");
  c->add_option("--model", a->features.model, "NeSS-ST model file (default the shipped model)");
  AddScoreThresholdOption(c, &a->score_threshold);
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
