// SPDX-License-Identifier: MIT
// TunePose (pose_tune.hpp): the grids of docs/evaluation.md section 8, every traced mAA equals an
// independent EvaluatePosePair + SummarizePose run with those options, the chosen values are the
// first argmax of R-mAA + t-mAA of each sweep, and bad inputs throw.
#include "ness/eval/pose_tune.hpp"

#include <gtest/gtest.h>

#include <random>

#include "ness/error.hpp"

#include "tests/eval/pose/synthetic_scene.hpp"

namespace ness {
namespace {

constexpr int kDims = 32;

// Features of one synthetic scene: matching descriptors (a shared random vector plus noise) for
// true correspondences, unrelated random descriptors for outliers, and distractors that make
// the ratio test bite.
void MakeFeatures(const test::SyntheticScene& s, std::mt19937& rng, Features* f0, Features* f1) {
  std::normal_distribution<float> g(0, 1);
  const int n = static_cast<int>(s.p0.size());
  f0->width = f1->width = 640;
  f0->height = f1->height = 480;
  f0->descriptors = cv::Mat(n, kDims, CV_32F);
  f1->descriptors = cv::Mat(n, kDims, CV_32F);
  std::uniform_real_distribution<float> noise_level(0.2f, 1.1f);
  for (int i = 0; i < n; ++i) {
    f0->points.emplace_back(static_cast<float>(s.p0[i].x), static_cast<float>(s.p0[i].y));
    f1->points.emplace_back(static_cast<float>(s.p1[i].x), static_cast<float>(s.p1[i].y));
    f0->scores.push_back(1.0f);
    f1->scores.push_back(1.0f);
    const float level = noise_level(rng);
    for (int d = 0; d < kDims; ++d) {
      const float base = g(rng);
      f0->descriptors.at<float>(i, d) = base;
      f1->descriptors.at<float>(i, d) = s.is_outlier[i] ? g(rng) : base + level * g(rng);
    }
  }
}

struct Fixture {
  std::vector<PosePair> pairs;
  std::vector<Features> f0, f1;
  std::vector<const Features*> p0, p1;
};

Fixture MakeFixture(int num_pairs) {
  Fixture fx;
  std::mt19937 rng(7);
  fx.f0.resize(num_pairs);
  fx.f1.resize(num_pairs);
  for (int k = 0; k < num_pairs; ++k) {
    test::SceneSpec spec;
    spec.num_points = 60;
    spec.noise_px = 0.8;
    spec.outlier_fraction = 0.3;
    const test::SyntheticScene s = test::MakeScene(spec, rng);
    PosePair p;
    p.image0 = "a" + std::to_string(k);
    p.image1 = "b" + std::to_string(k);
    p.K0 = s.K0;
    p.K1 = s.K1;
    p.T_0to1 = s.gt;
    fx.pairs.push_back(p);
    MakeFeatures(s, rng, &fx.f0[k], &fx.f1[k]);
  }
  for (int k = 0; k < num_pairs; ++k) {
    fx.p0.push_back(&fx.f0[k]);
    fx.p1.push_back(&fx.f1[k]);
  }
  return fx;
}

// R-mAA and t-mAA of every pair with `options`, through the untuned public path.
std::pair<double, double> Independent(const Fixture& fx, const PoseEvalOptions& options) {
  std::vector<PosePairResult> results;
  for (size_t i = 0; i < fx.pairs.size(); ++i)
    results.push_back(EvaluatePosePair(fx.f0[i], fx.f1[i], fx.pairs[i], options));
  EvalResult r;
  SummarizePose(results, fx.pairs, options.max_threshold_deg, &r);
  return {r.summaries.at("r_maa").at("all"), r.summaries.at("t_maa").at("all")};
}

size_t FirstArgmax(const std::vector<double>& r, const std::vector<double>& t) {
  size_t best = 0;
  for (size_t i = 1; i < r.size(); ++i)
    if (r[i] + t[i] > r[best] + t[best]) best = i;
  return best;
}

TEST(PoseTune, DefaultGridsAreTheSpecs) {
  const auto rf = DefaultPoseRatioGrid(PoseEstimator::kFundamental);
  const auto tf = DefaultPoseThresholdGrid(PoseEstimator::kFundamental);
  const auto re = DefaultPoseRatioGrid(PoseEstimator::kEssential);
  const auto te = DefaultPoseThresholdGrid(PoseEstimator::kEssential);
  ASSERT_EQ(rf.size(), 8u);
  EXPECT_DOUBLE_EQ(rf.front(), 0.93);
  EXPECT_DOUBLE_EQ(rf.back(), 1.0);
  ASSERT_EQ(tf.size(), 13u);
  EXPECT_DOUBLE_EQ(tf.front(), 0.5);
  EXPECT_DOUBLE_EQ(tf[7], 1.2);
  EXPECT_DOUBLE_EQ(tf.back(), 1.7);
  ASSERT_EQ(re.size(), 16u);
  EXPECT_DOUBLE_EQ(re.front(), 0.85);
  ASSERT_EQ(te.size(), 16u);
  EXPECT_DOUBLE_EQ(te.front(), 0.6);
  EXPECT_DOUBLE_EQ(te[1], 0.8);
  EXPECT_DOUBLE_EQ(te.back(), 3.6);
}

class PoseTuneSweep : public ::testing::TestWithParam<PoseEstimator> {};

TEST_P(PoseTuneSweep, TraceMatchesIndependentRunsAndPicksTheFirstArgmax) {
  const Fixture fx = MakeFixture(6);
  PoseEvalOptions options;
  options.estimator = GetParam();
  options.fundamental.max_iterations = 2000;
  options.essential.max_iterations = 500;
  options.match.ratio = 0.9;
  PoseTuningOptions tuning;
  tuning.ratio_grid = {0.6, 0.7, 0.8, 0.9, 1.0};
  tuning.threshold_grid = {0.3, 1.0, 2.5, 6.0};
  tuning.num_threads = 2;
  PoseTuningTrace trace;
  const PoseEvalOptions tuned = TunePose(fx.pairs, fx.p0, fx.p1, options, tuning, &trace);
  ASSERT_EQ(trace.ratio_r_maa.size(), tuning.ratio_grid.size());
  ASSERT_EQ(trace.threshold_r_maa.size(), tuning.threshold_grid.size());

  // Ratio sweep at the starting threshold.
  for (size_t k = 0; k < tuning.ratio_grid.size(); ++k) {
    PoseEvalOptions o = options;
    o.match.ratio = tuning.ratio_grid[k];
    const auto [r, t] = Independent(fx, o);
    EXPECT_DOUBLE_EQ(trace.ratio_r_maa[k], r) << "ratio " << o.match.ratio;
    EXPECT_DOUBLE_EQ(trace.ratio_t_maa[k], t) << "ratio " << o.match.ratio;
  }
  const double ratio = tuning.ratio_grid[FirstArgmax(trace.ratio_r_maa, trace.ratio_t_maa)];
  EXPECT_DOUBLE_EQ(trace.best_ratio, ratio);
  EXPECT_DOUBLE_EQ(tuned.match.ratio, ratio);
  // The sweep must see a difference, or it would test nothing.
  EXPECT_NE(trace.ratio_r_maa.front() + trace.ratio_t_maa.front(),
            trace.ratio_r_maa.back() + trace.ratio_t_maa.back());

  // Threshold sweep at the chosen ratio.
  for (size_t k = 0; k < tuning.threshold_grid.size(); ++k) {
    PoseEvalOptions o = options;
    o.match.ratio = ratio;
    o.fundamental.threshold_px = o.essential.threshold_px = tuning.threshold_grid[k];
    const auto [r, t] = Independent(fx, o);
    EXPECT_DOUBLE_EQ(trace.threshold_r_maa[k], r) << "threshold " << tuning.threshold_grid[k];
    EXPECT_DOUBLE_EQ(trace.threshold_t_maa[k], t) << "threshold " << tuning.threshold_grid[k];
  }
  const size_t bt = FirstArgmax(trace.threshold_r_maa, trace.threshold_t_maa);
  EXPECT_DOUBLE_EQ(trace.best_threshold, tuning.threshold_grid[bt]);
  EXPECT_DOUBLE_EQ(trace.best_r_maa, trace.threshold_r_maa[bt]);
  EXPECT_DOUBLE_EQ(trace.best_t_maa, trace.threshold_t_maa[bt]);
  const double chosen = GetParam() == PoseEstimator::kFundamental ? tuned.fundamental.threshold_px
                                                                  : tuned.essential.threshold_px;
  EXPECT_DOUBLE_EQ(chosen, tuning.threshold_grid[bt]);
}

INSTANTIATE_TEST_SUITE_P(FundamentalAndEssential,
                         PoseTuneSweep,
                         ::testing::Values(PoseEstimator::kFundamental, PoseEstimator::kEssential));

TEST(PoseTune, BadInputsThrow) {
  const Fixture fx = MakeFixture(2);
  PoseEvalOptions options;
  PoseTuningOptions tuning;
  EXPECT_THROW(TunePose({}, {}, {}, options, tuning), InvalidArgument);
  EXPECT_THROW(TunePose(fx.pairs, {fx.p0[0]}, fx.p1, options, tuning), InvalidArgument);
  EXPECT_THROW(TunePose(fx.pairs, {fx.p0[0], nullptr}, fx.p1, options, tuning), InvalidArgument);
  tuning.ratio_grid = {0.9, 1.5};
  EXPECT_THROW(TunePose(fx.pairs, fx.p0, fx.p1, options, tuning), InvalidArgument);
  tuning.ratio_grid = {0.9};
  tuning.threshold_grid = {-1.0};
  EXPECT_THROW(TunePose(fx.pairs, fx.p0, fx.p1, options, tuning), InvalidArgument);
}

}  // namespace
}  // namespace ness
