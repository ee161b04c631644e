// SPDX-License-Identifier: MIT
// The relative-pose protocol on one pair and its summary over a list (see pose_eval.hpp).
#include "ness/eval/pose_eval.hpp"

#include <chrono>
#include <map>

#include "ness/error.hpp"

#include "base/util/check_options.hpp"
#include "base/util/enum_names.hpp"
#include "libness/src/eval/accuracy.hpp"

namespace ness {
namespace {

double Since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

constexpr util::EnumName<PoseEstimator> kEstimatorNames[] = {
    {PoseEstimator::kFundamental, "fundamental"},
    {PoseEstimator::kEssential, "essential"},
};

}  // namespace

std::string ToString(PoseEstimator estimator) {
  return util::NameOf(kEstimatorNames, estimator, "essential");
}

PoseEstimator ParsePoseEstimator(const std::string& name) {
  if (const auto estimator = util::ValueNamed(kEstimatorNames, name)) return *estimator;
  throw InvalidArgument("unknown pose estimator '" + name +
                        "' (valid: " + util::NameList(kEstimatorNames) + ")");
}

bool PoseEvalOptions::Check(std::string* error) const {
  if (!fundamental.Check(error) || !essential.Check(error) || !match.Check(error)) return false;
  if (max_threshold_deg < 1) {
    if (error) *error = "Invalid PoseEvalOptions::max_threshold_deg. Violated constraint: >= 1";
    return false;
  }
  return true;
}

PosePairResult EvaluatePosePair(const Features& f0,
                                const Features& f1,
                                const PosePair& pair,
                                const PoseEvalOptions& options) {
  util::ThrowIfInvalid(options);
  std::vector<Match> matches;
  double match_seconds = 0;
  try {
    const auto t0 = std::chrono::steady_clock::now();
    if (f0.descriptors.rows > 0 && f1.descriptors.rows > 0) {
      matches = MatchDescriptors(f0.descriptors, f1.descriptors, options.match);
    }
    match_seconds = Since(t0);
  } catch (const std::exception& e) {  // a pair that throws is a failure, never dropped
    PosePairResult r;
    r.failure = std::string("threw: ") + e.what();
    return r;
  }
  PosePairResult r = EvaluatePoseFromMatches(f0, f1, matches, pair, options);
  r.match_seconds = match_seconds;
  return r;
}

PosePairResult EvaluatePoseFromMatches(const Features& f0,
                                       const Features& f1,
                                       const std::vector<Match>& matches,
                                       const PosePair& pair,
                                       const PoseEvalOptions& options) {
  util::ThrowIfInvalid(options);
  PosePairResult r;
  try {
    r.num_matches = static_cast<int>(matches.size());
    std::vector<cv::Point2d> p0, p1;
    const double o = options.pixel_offset;
    for (const Match& m : matches) {
      const cv::Point2f a = f0.points.at(m.index1), b = f1.points.at(m.index2);
      p0.emplace_back(a.x + o, a.y + o);
      p1.emplace_back(b.x + o, b.y + o);
    }
    const auto t0 = std::chrono::steady_clock::now();
    const PoseEstimate est =
        options.estimator == PoseEstimator::kFundamental
            ? EstimatePoseFundamental(p0, p1, pair.K0, pair.K1, options.fundamental)
            : EstimatePoseEssential(p0, p1, pair.K0, pair.K1, options.essential);
    r.estimate_seconds = Since(t0);
    r.success = est.success;
    r.failure = est.failure;
    r.num_inliers = est.num_inliers;
    r.error = ComputePoseError(est, pair.T_0to1);
  } catch (const std::exception& e) {  // a pair that throws is a failure, never dropped
    r = PosePairResult{};
    r.num_matches = static_cast<int>(matches.size());
    r.failure = std::string("threw: ") + e.what();
  }
  return r;
}

void SummarizePose(const std::vector<PosePairResult>& results,
                   const std::vector<PosePair>& pairs,
                   int max_threshold_deg,
                   EvalResult* out) {
  if (results.size() != pairs.size()) {
    throw InvalidArgument("SummarizePose: results and pairs differ in length");
  }
  std::map<std::string, std::vector<size_t>> splits;
  for (size_t i = 0; i < results.size(); ++i) {
    splits["all"].push_back(i);
    if (!pairs[i].category.empty()) splits[pairs[i].category].push_back(i);
  }
  if (splits.empty()) splits["all"];
  const std::vector<double> thresholds = PoseThresholdsDeg(max_threshold_deg);
  out->protocol = "pose";
  out->num_pairs = static_cast<int>(results.size());
  out->num_failures = 0;
  double inliers = 0, matches = 0;
  for (const auto& r : results) {
    out->num_failures += r.success ? 0 : 1;
    inliers += r.num_inliers;
    matches += r.num_matches;
  }
  const double n = std::max<double>(1.0, static_cast<double>(results.size()));
  out->summaries["num_inliers"]["all"] = inliers / n;
  out->summaries["num_matches"]["all"] = matches / n;
  out->curves["r_acc"].thresholds = thresholds;
  out->curves["t_acc"].thresholds = thresholds;
  for (const auto& [split, idx] : splits) {
    std::vector<double> er, et;
    for (size_t i : idx) {
      er.push_back(results[i].error.rotation_deg);
      et.push_back(results[i].error.translation_deg);
    }
    const auto r_acc = AccuracyCurve(er, thresholds);
    const auto t_acc = AccuracyCurve(et, thresholds);
    out->curves["r_acc"].values[split] = r_acc;
    out->curves["t_acc"].values[split] = t_acc;
    out->summaries["r_maa"][split] = MeanOf(r_acc);
    out->summaries["t_maa"][split] = MeanOf(t_acc);
  }
}

cv::Point2f UnrotatePoint(const cv::Point2f& p, int quarter_turns, int width, int height) {
  // One CCW quarter turn maps (x, y) of a W x H image to (y, W - 1 - x) of an H x W image.
  // Undo the turns one at a time, tracking the size of the image before each turn.
  const int k = ((quarter_turns % 4) + 4) % 4;
  cv::Point2f q = p;
  for (int i = k; i > 0; --i) {
    // Before turn i the image had size (w, h) = original if i odd-count... compute directly:
    const bool swapped = (i - 1) % 2 == 1;  // size before the i-th turn
    const int w = swapped ? height : width;
    q = cv::Point2f(static_cast<float>(w - 1) - q.y, q.x);
  }
  return q;
}

}  // namespace ness
