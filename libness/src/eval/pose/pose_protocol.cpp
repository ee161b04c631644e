// SPDX-License-Identifier: MIT
// EvaluatePoseProtocol / TunePoseProtocol (see ness/eval/pose_protocol.hpp): the list, the unique
// (image, rotation) keys, their features, then the pairs or the tuning sweeps.
#include "ness/eval/pose_protocol.hpp"

#include <atomic>
#include <chrono>
#include <filesystem>
#include <map>
#include <mutex>
#include <opencv2/core.hpp>
#include <utility>
#include <vector>

#include "ness/error.hpp"

#include "base/util/check_options.hpp"
#include "base/util/format.hpp"
#include "base/util/parallel_for.hpp"

namespace ness {
namespace {

namespace fs = std::filesystem;

double Now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// Everything both drivers share: the resolved options, the pairs and their features.
struct Prepared {
  double start = 0;
  PoseEvalOptions opt;
  PoseLayout layout = PoseLayout::kAuto;
  std::vector<PosePair> pairs;
  std::map<std::pair<std::string, int>, size_t> index;  // (image, rotation) -> features
  size_t num_images = 0;
  PoseFeatureSet features;
  int threads = 1;
  std::string method, dataset;

  const Features& First(const PosePair& p) const {
    return features.features[index.at({p.image0, p.rot0})];
  }
  const Features& Second(const PosePair& p) const {
    return features.features[index.at({p.image1, p.rot1})];
  }
};

Prepared Prepare(const PoseProtocolOptions& o) {
  Prepared p;
  p.start = Now();
  p.opt = o.eval;
  p.layout = o.layout == PoseLayout::kAuto ? DetectPoseLayout(o.pairs) : o.layout;
  p.opt.pixel_offset =
      o.pixel_offset >= 0 ? o.pixel_offset : (p.layout == PoseLayout::kPairsText ? 0.0 : 0.5);
  p.opt.match.num_threads = 1;  // pairs are parallel already
  util::ThrowIfInvalid(p.opt);
  util::ThrowIfInvalid(o.features);

  p.pairs = LoadPosePairs(o.pairs, o.root, p.layout);
  if (o.limit > 0 && static_cast<int>(p.pairs.size()) > o.limit) p.pairs.resize(o.limit);
  if (p.pairs.empty()) throw IoError("pair list '" + o.pairs + "' holds no pairs");
  const std::string root = o.root.empty() ? fs::path(o.pairs).parent_path().string() : o.root;
  p.threads = util::ResolveThreadCount(o.num_threads);

  std::vector<PoseImage> images;
  for (const auto& pair : p.pairs) {
    for (auto key :
         {std::make_pair(pair.image0, pair.rot0), std::make_pair(pair.image1, pair.rot1)}) {
      if (p.index.emplace(key, images.size()).second) images.push_back({key.first, key.second});
    }
  }
  p.num_images = images.size();
  if (o.progress)
    o.progress(util::Format("eval pose: %zu pairs, %zu images, %s, %s + %s, %d threads",
                            p.pairs.size(),
                            images.size(),
                            ToString(p.opt.estimator).c_str(),
                            o.features.detector.c_str(),
                            o.features.descriptor.c_str(),
                            p.threads));

  PoseFeatureOptions fo;
  fo.features = o.features;
  fo.root = root;
  fo.cache_path = o.cache;
  fo.num_threads = p.threads;
  fo.progress = o.progress;
  p.features = ExtractPoseFeatures(images, fo);
  p.method = o.method.empty() ? o.features.detector + "+" + o.features.descriptor : o.method;
  p.dataset = o.dataset.empty() ? fs::path(o.pairs).stem().string() : o.dataset;
  return p;
}

}  // namespace

EvalResult EvaluatePoseProtocol(const PoseProtocolOptions& options) {
  const Prepared p = Prepare(options);
  const PoseEvalOptions& opt = p.opt;
  const bool essential = opt.estimator == PoseEstimator::kEssential;

  const size_t n = p.pairs.size();
  std::vector<PosePairResult> results(n);
  std::atomic<size_t> done{0};
  std::atomic<double> last{0};
  std::mutex print_mutex;
  const double t_pairs = Now();
  util::ParallelFor(n, p.threads, [&](size_t i) {
    const PosePair& pair = p.pairs[i];
    results[i] = EvaluatePosePair(p.First(pair), p.Second(pair), pair, opt);
    const size_t d = ++done;
    if (!options.progress) return;
    const double now = Now();
    if (now - last.load() > 2.0 || d == n) {
      std::lock_guard<std::mutex> lock(print_mutex);
      last = now;
      options.progress(util::Format("pairs %zu/%zu (%.1f s)", d, n, now - t_pairs));
    }
  });
  const double pairs_wall = Now() - t_pairs;

  EvalResult r;
  r.method = p.method;
  r.dataset = p.dataset;
  SummarizePose(results, p.pairs, opt.max_threshold_deg, &r);
  const FeatureOptions& f = options.features;
  r.text_parameters["estimator"] = ToString(opt.estimator);
  r.text_parameters["layout"] = ToString(p.layout);
  r.text_parameters["detector"] = f.detector;
  r.text_parameters["descriptor"] = f.descriptor;
  r.numeric_parameters["num_keypoints"] = f.num_keypoints;
  r.numeric_parameters["patch_size"] = f.patch_size;
  r.numeric_parameters["score_threshold"] = f.score_threshold;
  const DetectorSettings settings = f.EffectiveSettings();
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
  for (double s : p.features.extract_seconds) ex += s;
  for (const auto& pr : results) {
    mt += pr.match_seconds;
    es += pr.estimate_seconds;
  }
  r.timing["extract_per_image"] = p.features.extracted > 0 ? ex / p.features.extracted : 0.0;
  r.numeric_parameters["num_images"] = static_cast<double>(p.num_images);
  r.numeric_parameters["feature_cache_hits"] = p.features.cache_hits;
  r.numeric_parameters["images_extracted"] = p.features.extracted;
  r.timing["match_per_pair"] = mt / static_cast<double>(n);
  r.timing["estimate_per_pair"] = es / static_cast<double>(n);
  r.timing["extract_wall"] = p.features.wall_seconds;
  r.timing["pairs_wall"] = pairs_wall;
  r.timing["total_s"] = Now() - p.start;  // list loading + features (cache hits are free) + pairs
  r.versions["opencv"] = CV_VERSION;
  return r;
}

PoseProtocolTuning TunePoseProtocol(const PoseProtocolOptions& options) {
  const Prepared p = Prepare(options);
  std::vector<const Features*> f0, f1;
  for (const auto& pair : p.pairs) {
    f0.push_back(&p.First(pair));
    f1.push_back(&p.Second(pair));
  }
  PoseTuningOptions tuning;
  tuning.num_threads = p.threads;
  tuning.progress = options.progress;
  PoseProtocolTuning t;
  t.tuned = TunePose(p.pairs, f0, f1, p.opt, tuning, &t.trace);
  t.num_pairs = p.pairs.size();
  t.method = p.method;
  t.dataset = p.dataset;
  return t;
}

}  // namespace ness
