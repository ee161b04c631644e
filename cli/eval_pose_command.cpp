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
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <thread>

#include "ness/error.hpp"
#include "ness/eval_features.hpp"
#include "ness/eval_result.hpp"
#include "ness/pose_eval.hpp"

#include "cli/commands.hpp"

namespace ness::cli {
namespace {

namespace fs = std::filesystem;

struct EvalPoseArgs {
  std::string pairs, root, layout = "auto", estimator = "fundamental", output, method, dataset;
  std::string usac = "magsac";
  FeatureOptions features;
  double ratio = -1, threshold = -1, pixel_offset = -1;
  int max_iterations = -1, threads = 0, limit = 0;
};

double Now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// Runs fn(i) for i in [0, n) on `threads` workers, printing progress every ~2 s.
template <typename Fn>
void ParallelFor(size_t n, int threads, const char* what, Fn&& fn) {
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
        if (now - last.load() > 2.0 || d == n) {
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
  std::fprintf(stderr, "\n");
  if (!first_error.empty()) throw Error(first_error);
}

void RunEvalPose(const EvalPoseArgs& a) {
  PoseEvalOptions opt;
  opt.estimator = ParsePoseEstimator(a.estimator);
  const bool essential = opt.estimator == PoseEstimator::kEssential;
  // Spec defaults (NeSS-ST tuned values): IMC-PT F 0.99 / 0.6 px, ScanNet E 0.90 / 2.2 px.
  opt.match.ratio = a.ratio > 0 ? a.ratio : (essential ? 0.90 : 0.99);
  opt.fundamental.threshold_px = a.threshold > 0 ? a.threshold : 0.6;
  opt.essential.threshold_px = a.threshold > 0 ? a.threshold : 2.2;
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
  std::string error;
  if (!opt.Check(&error) || !a.features.Check(&error)) throw InvalidArgument(error);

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
  std::fprintf(stderr,
               "eval pose: %zu pairs, %zu images, %s, %s + %s, %d threads\n",
               pairs.size(),
               images.size(),
               a.estimator.c_str(),
               a.features.detector.c_str(),
               a.features.descriptor.c_str(),
               threads);

  std::vector<Features> features(images.size());
  std::vector<double> extract_seconds(images.size());
  struct ExtractFn {
    const EvalPoseArgs& a;
    const std::string& root;
    const std::vector<std::pair<std::string, int>>& images;
    std::vector<Features>& features;
    std::vector<double>& seconds;
    std::unique_ptr<FeatureExtractor> MakeState(int) {
      return FeatureExtractor::Create(a.features);
    }
    void operator()(std::unique_ptr<FeatureExtractor>& ex, size_t i) {
      const std::string path = (fs::path(root) / images[i].first).string();
      cv::Mat img = cv::imread(path, cv::IMREAD_GRAYSCALE);
      if (img.empty()) throw IoError("cannot read image '" + path + "'");
      const int rot = images[i].second;
      cv::Mat rotated = img;
      for (int k = 0; k < rot; ++k) cv::rotate(rotated, rotated, cv::ROTATE_90_COUNTERCLOCKWISE);
      const double t0 = Now();
      Features f = ex->Extract(rotated);
      seconds[i] = Now() - t0;
      for (auto& p : f.points) p = UnrotatePoint(p, rot, img.cols, img.rows);
      f.width = img.cols;
      f.height = img.rows;
      features[i] = std::move(f);
    }
  };
  const double t_extract = Now();
  ParallelFor(
      images.size(), threads, "features", ExtractFn{a, root, images, features, extract_seconds});
  const double extract_wall = Now() - t_extract;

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
  ParallelFor(pairs.size(), threads, "pairs", PairFn{pairs, index, features, opt, results});
  const double pairs_wall = Now() - t_pairs;

  EvalResult r;
  r.method = a.method.empty() ? a.features.detector + "+" + a.features.descriptor : a.method;
  r.dataset = a.dataset.empty() ? fs::path(a.pairs).stem().string() : a.dataset;
  SummarizePose(results, pairs, opt.max_threshold_deg, &r);
  r.text_parameters["estimator"] = a.estimator;
  r.text_parameters["layout"] = ToString(layout);
  r.text_parameters["detector"] = a.features.detector;
  r.text_parameters["descriptor"] = a.features.descriptor;
  r.numeric_parameters["num_keypoints"] = a.features.num_keypoints;
  r.numeric_parameters["patch_size"] = a.features.patch_size;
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
  for (double s : extract_seconds) ex += s;
  for (const auto& pr : results) {
    mt += pr.match_seconds;
    es += pr.estimate_seconds;
  }
  r.timing["extract_per_image"] = ex / static_cast<double>(images.size());
  r.timing["match_per_pair"] = mt / static_cast<double>(pairs.size());
  r.timing["estimate_per_pair"] = es / static_cast<double>(pairs.size());
  r.timing["extract_wall"] = extract_wall;
  r.timing["pairs_wall"] = pairs_wall;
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

CLI::App* SubcommandOf(CLI::App& app, const std::string& name, const std::string& description) {
  for (CLI::App* sub : app.get_subcommands([](CLI::App*) { return true; })) {
    if (sub->get_name() == name) return sub;
  }
  CLI::App* sub = app.add_subcommand(name, description);
  sub->require_subcommand(1);
  return sub;
}

}  // namespace

void RegisterEvalPoseCommand(CLI::App& app) {
  auto a = std::make_shared<EvalPoseArgs>();
  CLI::App* eval = SubcommandOf(app, "eval", "Evaluate a detector on a benchmark");
  CLI::App* c = eval->add_subcommand("pose", "Relative-pose mAA on a pair list with ground truth");
  c->add_option("--pairs", a->pairs, "pairs text file or IMC-PT/MegaDepth/ScanNet CSV list")
      ->required();
  c->add_option("--root", a->root, "dataset root for relative paths (default: the list's folder)");
  c->add_option("--layout", a->layout, "auto, pairs, imcpt, megadepth, scannet (default: auto)");
  c->add_option("--estimator", a->estimator, "fundamental (OpenCV USAC) or essential (OpenGV)");
  c->add_option("--detector", a->features.detector, "detector name")->required();
  c->add_option("--num-keypoints", a->features.num_keypoints, "top-k keypoints (default 2048)");
  c->add_option("--descriptor", a->features.descriptor, "descriptor (default rootsift)");
  c->add_option("--model", a->features.model, "NeSS-ST model file");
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
  c->add_option("--limit", a->limit, "evaluate only the first N pairs");
  c->add_option("--method", a->method, "method name in the result (default detector+descriptor)");
  c->add_option("--dataset", a->dataset, "dataset name in the result (default: list file stem)");
  c->add_option("--output", a->output, "result JSON file")->required();
  AddDeviceOptions(c, &a->features.device);
  c->callback([a] { RunEvalPose(*a); });
}

}  // namespace ness::cli
