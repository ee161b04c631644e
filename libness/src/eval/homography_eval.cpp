// SPDX-License-Identifier: MIT
// The HPatches protocol driver (ness/eval/homography_eval.hpp): extraction (cached, resumable),
// two-way nearest-neighbour searches once per pair, then scoring per (ratio, threshold), in
// parallel over pairs with results stored by pair index (deterministic for any thread count).
#include "ness/eval/homography_eval.hpp"

#include <flann/config.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <thread>

#include "ness/error.hpp"
#include "ness/version.hpp"

#include "base/util/check_options.hpp"
#include "base/util/format.hpp"
#include "base/util/parallel_for.hpp"
#include "feature_cache.hpp"
#include "libness/src/eval/accuracy.hpp"

namespace ness {
namespace {

using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

using util::ParallelFor;
using util::ResolveThreadCount;

class Progress {
 public:
  Progress(ProgressCallback report, std::string what, int total)
      : report_(std::move(report)), what_(std::move(what)), total_(total) {}
  void Step() {
    if (!report_) return;
    std::lock_guard<std::mutex> lock(mu_);
    ++done_;
    const int pct = total_ ? 100 * done_ / total_ : 100;
    if (pct >= next_pct_ || done_ == total_) {
      report_(util::Format("[ness eval] %s %d/%d (%d%%)", what_.c_str(), done_, total_, pct));
      next_pct_ = pct + 10;
    }
  }

 private:
  ProgressCallback report_;
  std::string what_;
  int total_;
  int done_ = 0;
  int next_pct_ = 0;
  std::mutex mu_;
};

struct PairSearch {
  NeighborPairs nn12, nn21;
  std::string error;  // search failed (counted as a failed pair)
};

struct PairScore {
  std::vector<double> rep, mma;
  LocalizationError le;  // classical pass only
  double corner_error = std::numeric_limits<double>::infinity();
  int num_matches = 0, num_inliers = 0;
  std::string failure;
};

std::vector<PairSearch> SearchPairs(const std::vector<HomographyPair>& pairs,
                                    const FeatureSet& fs,
                                    int threads,
                                    const ProgressCallback& progress) {
  std::vector<PairSearch> out(pairs.size());
  Progress prog(progress, "matching", static_cast<int>(pairs.size()));
  ParallelFor(pairs.size(), threads, [&](size_t i) {
    try {
      const Features& a = fs.Get(pairs[i].image1);
      const Features& b = fs.Get(pairs[i].image2);
      if (a.descriptors.rows > 0 && b.descriptors.rows > 0) {
        out[i].nn12 = FindTwoNearest(a.descriptors, b.descriptors, 1);
        out[i].nn21 = FindTwoNearest(b.descriptors, a.descriptors, 1);
      }
    } catch (const std::exception& e) {
      out[i].error = e.what();
    }
    prog.Step();
  });
  return out;
}

PairScore ScorePair(const HomographyPair& pair,
                    const cv::Matx33d& h_gt,
                    const Features& a,
                    const Features& b,
                    const PairSearch& search,
                    const HomographyEvalOptions& opt,
                    bool classical) {
  PairScore s;
  const auto ct = ClassicalThresholds();
  s.rep.assign(ct.size(), 0.0);
  s.mma.assign(ct.size(), 0.0);
  try {
    if (!search.error.empty()) throw Error(search.error);
    if (classical) {
      s.rep = Repeatability(a.points, b.points, h_gt, b.width, b.height, ct);
      s.le = MeasureLocalizationError(
          a.points, b.points, h_gt, b.width, b.height, opt.localization_threshold);
      MatchOptions mo;
      mo.ratio = opt.classical_ratio;
      const auto m = MatchFromNeighbors(search.nn12, search.nn21, mo);
      s.mma = MatchingAccuracy(a.points, b.points, m, h_gt, b.width, b.height, ct);
    }
    MatchOptions mo;
    mo.ratio = opt.ratio;
    const auto matches = MatchFromNeighbors(search.nn12, search.nn21, mo);
    const HomographyEstimate est = EstimateHomography(a.points, b.points, matches, opt.ransac);
    s.num_matches = est.num_matches;
    s.num_inliers = est.num_inliers;
    s.corner_error = CornerError(h_gt, est, a.width, a.height);
    if (!est.ok) s.failure = est.failure;
  } catch (const std::exception& e) {
    s.failure = std::string("pair ") + pair.image1 + " -> " + pair.image2 + " threw: " + e.what();
    s.corner_error = std::numeric_limits<double>::infinity();
  }
  return s;
}

std::vector<cv::Matx33d> ReadHomographies(const std::vector<HomographyPair>& pairs) {
  std::vector<cv::Matx33d> hs;
  for (const auto& p : pairs) hs.push_back(ReadHomographyFile(p.homography));
  return hs;
}

std::vector<PairScore> ScoreAll(const std::vector<HomographyPair>& pairs,
                                const std::vector<cv::Matx33d>& hs,
                                const FeatureSet& fs,
                                const std::vector<PairSearch>& searches,
                                const HomographyEvalOptions& opt,
                                bool classical,
                                const ProgressCallback& progress) {
  std::vector<PairScore> scores(pairs.size());
  Progress prog(progress, "estimation", static_cast<int>(pairs.size()));
  ParallelFor(pairs.size(), ResolveThreadCount(opt.num_threads), [&](size_t i) {
    scores[i] = ScorePair(pairs[i],
                          hs[i],
                          fs.Get(pairs[i].image1),
                          fs.Get(pairs[i].image2),
                          searches[i],
                          opt,
                          classical);
    prog.Step();
  });
  return scores;
}

double HMaa(const std::vector<PairScore>& scores) {
  std::vector<double> errors;
  for (const auto& s : scores) errors.push_back(s.corner_error);
  return MeanOf(AccuracyCurve(errors, HomographyThresholds()));
}

}  // namespace

bool HomographyEvalOptions::Check(std::string* error) const {
  if (!features.Check(error)) return false;
  MatchOptions m;
  m.ratio = ratio;
  if (!m.Check(error)) return false;
  m.ratio = classical_ratio;
  if (!m.Check(error)) return false;
  if (!ransac.Check(error)) return false;
  if (!(localization_threshold > 0) || !std::isfinite(localization_threshold)) {
    if (error)
      *error = "Invalid HomographyEvalOptions::localization_threshold = " +
               std::to_string(localization_threshold) + ". Violated constraint: finite and > 0";
    return false;
  }
  if (num_threads < 0) {
    if (error) *error = "Invalid HomographyEvalOptions::num_threads: must be >= 0";
    return false;
  }
  return true;
}

const Features& FeatureSet::Get(const std::string& key) const {
  for (size_t i = 0; i < keys.size(); ++i)
    if (keys[i] == key) return features[i];
  throw InvalidArgument("FeatureSet: no features for " + key);
}

FeatureSet ExtractFeatures(const std::vector<HomographyPair>& pairs,
                           const HomographyEvalOptions& options) {
  util::ThrowIfInvalid(options);
  FeatureSet fs;
  std::map<std::string, int> seen;
  for (const auto& p : pairs) {
    for (const std::string* k : {&p.image1, &p.image2}) {
      if (seen.emplace(*k, static_cast<int>(fs.keys.size())).second) fs.keys.push_back(*k);
    }
  }
  fs.features.resize(fs.keys.size());
  std::unique_ptr<eval::FeatureCache> cache;
  if (!options.cache_path.empty())
    cache = std::make_unique<eval::FeatureCache>(options.cache_path,
                                                 eval::FeatureSignature(options.features));
  std::vector<int> todo;
  for (size_t i = 0; i < fs.keys.size(); ++i) {
    if (cache && cache->Load(fs.keys[i], &fs.features[i])) {
      ++fs.cache_hits;
    } else {
      todo.push_back(static_cast<int>(i));
    }
  }
  if (options.progress && cache) {
    options.progress(util::Format("[ness eval] feature cache %s: %d of %zu images cached",
                                  options.cache_path.c_str(),
                                  fs.cache_hits,
                                  fs.keys.size()));
  }
  // Our detectors own one device queue: one extraction thread. OpenCV detectors: one per core.
  const bool ours =
      !(options.features.detector == "sift" || options.features.detector == "orb" ||
        options.features.detector == "akaze" || options.features.detector == "cv-shi-tomasi");
  const int threads =
      ours ? 1 : std::min<int>(ResolveThreadCount(options.num_threads), todo.size());
  std::vector<std::unique_ptr<FeatureExtractor>> extractors;
  for (int t = 0; t < std::max(1, threads); ++t)
    extractors.push_back(FeatureExtractor::Create(options.features));
  std::mutex mu;
  std::atomic<int> next{0};
  std::string first_error;
  Progress prog(options.progress, "features", static_cast<int>(todo.size()));
  const auto t0 = Clock::now();
  auto worker = [&](int t) {
    for (int n = next++; n < static_cast<int>(todo.size()); n = next++) {
      const int i = todo[n];
      try {
        cv::Mat img = cv::imread(fs.keys[i], cv::IMREAD_GRAYSCALE);
        if (img.empty()) throw IoError(fs.keys[i] + ": cannot read image");
        Features f = extractors[t]->Extract(img);
        std::lock_guard<std::mutex> lock(mu);
        if (cache) cache->Store(fs.keys[i], f);
        fs.features[i] = std::move(f);
      } catch (const std::exception& e) {
        std::lock_guard<std::mutex> lock(mu);
        if (first_error.empty()) first_error = e.what();
        next = static_cast<int>(todo.size());  // stop early
      }
      prog.Step();
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(worker, t);
  worker(0);
  for (auto& th : pool) th.join();
  fs.extract_seconds = Seconds(t0, Clock::now());
  if (!first_error.empty()) throw IoError("feature extraction failed: " + first_error);
  return fs;
}

EvalResult EvaluateHomography(const std::vector<HomographyPair>& pairs,
                              const HomographyEvalOptions& opt) {
  util::ThrowIfInvalid(opt);
  if (pairs.empty()) throw InvalidArgument("EvaluateHomography: no pairs");
  const auto t0 = Clock::now();
  const auto hs = ReadHomographies(pairs);
  FeatureSet fs = ExtractFeatures(pairs, opt);
  const auto t1 = Clock::now();
  const auto searches = SearchPairs(pairs, fs, ResolveThreadCount(opt.num_threads), opt.progress);
  const auto t2 = Clock::now();
  const auto scores = ScoreAll(pairs, hs, fs, searches, opt, true, opt.progress);
  const auto t3 = Clock::now();

  EvalResult r;
  r.protocol = "homography";
  r.method = opt.features.detector + "+" + opt.features.descriptor;
  r.dataset = opt.dataset.empty() ? "hpatches" : opt.dataset;
  r.num_pairs = static_cast<int>(pairs.size());
  const std::map<std::string, std::function<bool(const HomographyPair&)>> splits = {
      {"all", [](const HomographyPair&) { return true; }},
      {"illumination", [](const HomographyPair& p) { return p.illumination; }},
      {"viewpoint", [](const HomographyPair& p) { return !p.illumination; }}};
  const auto ct = ClassicalThresholds(), ht = HomographyThresholds();
  r.curves["mma"].thresholds = ct;
  r.curves["repeatability"].thresholds = ct;
  r.curves["h_acc"].thresholds = ht;
  double matches = 0, inliers = 0, keypoints = 0;
  for (size_t i = 0; i < pairs.size(); ++i) {
    if (!scores[i].failure.empty()) ++r.num_failures;
    matches += scores[i].num_matches;
    inliers += scores[i].num_inliers;
  }
  for (const auto& f : fs.features) keypoints += f.points.size();
  for (const auto& [name, in_split] : splits) {
    std::vector<double> errors, mma(ct.size(), 0.0), rep(ct.size(), 0.0);
    int n = 0, le_pairs = 0;
    double le_sum = 0;
    for (size_t i = 0; i < pairs.size(); ++i) {
      if (!in_split(pairs[i])) continue;
      ++n;
      errors.push_back(scores[i].corner_error);
      if (scores[i].le.num_correct > 0) {
        le_sum += scores[i].le.mean_px;
        ++le_pairs;
      }
      for (size_t t = 0; t < ct.size(); ++t) {
        mma[t] += scores[i].mma[t];
        rep[t] += scores[i].rep[t];
      }
    }
    if (n == 0) continue;  // e.g. a benchmark without illumination sequences
    for (size_t t = 0; t < ct.size(); ++t) {
      mma[t] /= n;
      rep[t] /= n;
    }
    const auto acc = AccuracyCurve(errors, ht);
    r.curves["mma"].values[name] = mma;
    r.curves["repeatability"].values[name] = rep;
    r.curves["h_acc"].values[name] = acc;
    r.summaries["h_maa"][name] = MeanOf(acc);
    r.summaries["localization_error"][name] = le_pairs > 0 ? le_sum / le_pairs : std::nan("");
    r.summaries["localization_error_excluded"][name] = n - le_pairs;
    r.summaries["split_pairs"][name] = n;
  }
  r.summaries["mean_counts"]["keypoints"] = keypoints / std::max<size_t>(1, fs.features.size());
  r.summaries["mean_counts"]["matches"] = matches / pairs.size();
  r.summaries["mean_counts"]["inliers"] = inliers / pairs.size();
  r.text_parameters["detector"] = opt.features.detector;
  r.text_parameters["descriptor"] = opt.features.descriptor;
  r.text_parameters["estimator"] = "cv::findHomography RANSAC";
  r.numeric_parameters["num_keypoints"] = opt.features.num_keypoints;
  r.numeric_parameters["patch_size"] = opt.features.patch_size;
  r.numeric_parameters["score_threshold"] = opt.features.score_threshold;
  r.numeric_parameters["lowe_ratio"] = opt.ratio;
  r.numeric_parameters["classical_lowe_ratio"] = opt.classical_ratio;
  r.numeric_parameters["inlier_threshold_px"] = opt.ransac.threshold;
  r.numeric_parameters["ransac_max_iterations"] = opt.ransac.max_iterations;
  r.numeric_parameters["ransac_confidence"] = opt.ransac.confidence;
  r.numeric_parameters["min_inliers"] = opt.ransac.min_inliers;
  r.numeric_parameters["localization_threshold_px"] = opt.localization_threshold;
  const DetectorSettings settings = opt.features.EffectiveSettings();
  r.numeric_parameters.insert(settings.numeric.begin(), settings.numeric.end());
  r.text_parameters.insert(settings.text.begin(), settings.text.end());
  r.timing["total_s"] = Seconds(t0, t3);
  r.timing["features_s"] = fs.extract_seconds;
  r.timing["features_per_image_ms"] =
      fs.keys.size() > static_cast<size_t>(fs.cache_hits)
          ? 1000.0 * fs.extract_seconds / (fs.keys.size() - fs.cache_hits)
          : 0.0;
  r.timing["matching_s"] = Seconds(t1, t2);
  r.timing["estimation_s"] = Seconds(t2, t3);
  r.numeric_parameters["num_images"] = static_cast<double>(fs.keys.size());
  r.numeric_parameters["feature_cache_hits"] = fs.cache_hits;
  r.versions["ness"] = NESS_VERSION;
  r.versions["opencv"] = CV_VERSION;
  r.versions["flann"] = FLANN_VERSION_;
  if (opt.progress && r.num_failures > 0) {
    for (size_t i = 0; i < pairs.size(); ++i) {
      if (!scores[i].failure.empty())
        opt.progress(util::Format("[ness eval] failure: %s -> %s: %s",
                                  pairs[i].image1.c_str(),
                                  pairs[i].image2.c_str(),
                                  scores[i].failure.c_str()));
    }
  }
  return r;
}

std::vector<double> DefaultRatioGrid() {
  std::vector<double> g;
  for (int i = 85; i <= 100; ++i) g.push_back(i / 100.0);
  return g;
}

std::vector<double> DefaultThresholdGrid() {
  std::vector<double> g;
  for (int i = 10; i <= 80; i += 2) g.push_back(i / 10.0);
  return g;
}

HomographyEvalOptions TuneHomography(const std::vector<HomographyPair>& pairs,
                                     const HomographyEvalOptions& options,
                                     const std::vector<double>& ratio_grid,
                                     const std::vector<double>& threshold_grid,
                                     TuningTrace* trace) {
  util::ThrowIfInvalid(options);
  if (pairs.empty()) throw InvalidArgument("TuneHomography: no pairs");
  if (ratio_grid.empty() || threshold_grid.empty())
    throw InvalidArgument("TuneHomography: empty grid");
  const auto hs = ReadHomographies(pairs);
  const FeatureSet fs = ExtractFeatures(pairs, options);
  const auto searches =
      SearchPairs(pairs, fs, ResolveThreadCount(options.num_threads), options.progress);
  TuningTrace t;
  HomographyEvalOptions cur = options;
  auto sweep = [&](const std::vector<double>& grid, bool is_ratio, std::vector<double>* maa) {
    double best = -1, best_v = grid[0];
    for (double v : grid) {
      (is_ratio ? cur.ratio : cur.ransac.threshold) = v;
      const double m = HMaa(ScoreAll(pairs, hs, fs, searches, cur, false, nullptr));
      maa->push_back(m);
      if (options.progress)
        options.progress(util::Format(
            "[ness eval] tune %s = %.3f: H-mAA %.4f", is_ratio ? "ratio" : "threshold", v, m));
      if (m > best) {
        best = m;
        best_v = v;
      }
    }
    (is_ratio ? cur.ratio : cur.ransac.threshold) = best_v;
    return best;
  };
  t.ratio_grid = ratio_grid;
  t.threshold_grid = threshold_grid;
  sweep(ratio_grid, true, &t.ratio_maa);
  t.best_maa = sweep(threshold_grid, false, &t.threshold_maa);
  t.best_ratio = cur.ratio;
  t.best_threshold = cur.ransac.threshold;
  if (trace) *trace = t;
  return cur;
}

}  // namespace ness
