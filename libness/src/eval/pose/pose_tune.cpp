// SPDX-License-Identifier: MIT
// Lowe ratio, then inlier threshold, sweeps of the pose protocol (see pose_tune.hpp).
#include "ness/eval/pose_tune.hpp"

#include <algorithm>
#include <cmath>

#include "ness/error.hpp"

#include "base/util/check_options.hpp"
#include "base/util/format.hpp"
#include "base/util/parallel_for.hpp"

namespace ness {
namespace {

// first, first + step, ..., last (inclusive), computed from integer steps (no drift).
std::vector<double> Range(double first, double last, double step) {
  std::vector<double> v;
  const int n = static_cast<int>(std::lround((last - first) / step));
  for (int i = 0; i <= n; ++i) v.push_back(std::round((first + i * step) * 1000.0) / 1000.0);
  return v;
}

using util::ParallelFor;

double& ThresholdOf(PoseEvalOptions& o) {
  return o.estimator == PoseEstimator::kFundamental ? o.fundamental.threshold_px
                                                    : o.essential.threshold_px;
}

}  // namespace

std::vector<double> DefaultPoseRatioGrid(PoseEstimator estimator) {
  return estimator == PoseEstimator::kFundamental ? Range(0.93, 1.00, 0.01)
                                                  : Range(0.85, 1.00, 0.01);
}

std::vector<double> DefaultPoseThresholdGrid(PoseEstimator estimator) {
  return estimator == PoseEstimator::kFundamental ? Range(0.5, 1.7, 0.1) : Range(0.6, 3.6, 0.2);
}

PoseEvalOptions TunePose(const std::vector<PosePair>& pairs,
                         const std::vector<const Features*>& features0,
                         const std::vector<const Features*>& features1,
                         const PoseEvalOptions& options,
                         const PoseTuningOptions& tuning,
                         PoseTuningTrace* trace) {
  util::ThrowIfInvalid(options);
  if (pairs.empty()) throw InvalidArgument("TunePose: no pairs");
  if (features0.size() != pairs.size() || features1.size() != pairs.size())
    throw InvalidArgument("TunePose: features0 / features1 must hold one entry per pair");
  for (size_t i = 0; i < pairs.size(); ++i)
    if (features0[i] == nullptr || features1[i] == nullptr)
      throw InvalidArgument("TunePose: null features for pair " + std::to_string(i));
  PoseTuningTrace t;
  t.ratio_grid =
      tuning.ratio_grid.empty() ? DefaultPoseRatioGrid(options.estimator) : tuning.ratio_grid;
  t.threshold_grid = tuning.threshold_grid.empty() ? DefaultPoseThresholdGrid(options.estimator)
                                                   : tuning.threshold_grid;
  for (double r : t.ratio_grid)
    if (!(r > 0 && r <= 1)) throw InvalidArgument("TunePose: ratio grid values must be in (0, 1]");
  for (double v : t.threshold_grid)
    if (!(v > 0 && std::isfinite(v)))
      throw InvalidArgument("TunePose: threshold grid values must be > 0");
  const int threads = util::ResolveThreadCount(tuning.num_threads);

  // The two-nearest-neighbour searches of every pair, once.
  struct Search {
    NeighborPairs nn01, nn10;
    bool empty = true;
  };
  std::vector<Search> searches(pairs.size());
  ParallelFor(pairs.size(), threads, [&](size_t i) {
    const Features &a = *features0[i], &b = *features1[i];
    if (a.descriptors.rows == 0 || b.descriptors.rows == 0) return;
    searches[i].nn01 = FindTwoNearest(a.descriptors, b.descriptors, 1);
    searches[i].nn10 = FindTwoNearest(b.descriptors, a.descriptors, 1);
    searches[i].empty = false;
  });

  PoseEvalOptions cur = options;
  cur.match.num_threads = 1;
  // mAA (R, t) of every pair under `cur`.
  auto score = [&](double* r_maa, double* t_maa) {
    std::vector<PosePairResult> results(pairs.size());
    ParallelFor(pairs.size(), threads, [&](size_t i) {
      const std::vector<Match> matches =
          searches[i].empty ? std::vector<Match>{}
                            : MatchFromNeighbors(searches[i].nn01, searches[i].nn10, cur.match);
      results[i] = EvaluatePoseFromMatches(*features0[i], *features1[i], matches, pairs[i], cur);
    });
    EvalResult summary;
    SummarizePose(results, pairs, cur.max_threshold_deg, &summary);
    *r_maa = summary.summaries.at("r_maa").at("all");
    *t_maa = summary.summaries.at("t_maa").at("all");
  };
  auto sweep = [&](const std::vector<double>& grid,
                   bool is_ratio,
                   std::vector<double>* rs,
                   std::vector<double>* ts) {
    double best = -1, best_v = grid[0];
    for (double v : grid) {
      (is_ratio ? cur.match.ratio : ThresholdOf(cur)) = v;
      double r = 0, tm = 0;
      score(&r, &tm);
      rs->push_back(r);
      ts->push_back(tm);
      if (tuning.progress)
        tuning.progress(util::Format("[ness eval] tune %s = %.3f: R-mAA %.4f t-mAA %.4f",
                                     is_ratio ? "ratio" : "threshold",
                                     v,
                                     r,
                                     tm));
      if (r + tm > best) {
        best = r + tm;
        best_v = v;
        t.best_r_maa = r;
        t.best_t_maa = tm;
      }
    }
    (is_ratio ? cur.match.ratio : ThresholdOf(cur)) = best_v;
  };
  sweep(t.ratio_grid, true, &t.ratio_r_maa, &t.ratio_t_maa);
  sweep(t.threshold_grid, false, &t.threshold_r_maa, &t.threshold_t_maa);
  t.best_ratio = cur.match.ratio;
  t.best_threshold = ThresholdOf(cur);
  if (trace) *trace = t;
  PoseEvalOptions out = options;
  out.match.ratio = cur.match.ratio;
  ThresholdOf(out) = ThresholdOf(cur);
  return out;
}

}  // namespace ness
