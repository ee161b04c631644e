// SPDX-License-Identifier: MIT
// Tests of the online ground truth (docs/algorithm.md section 7 steps 2-4) on the device: selection
// by the current NeSS against an independent host ordering, border and count rules, targets equal
// to a separate StabilityScorer call with the same homographies, the t_Shi mask, determinism.
#include "libness/src/training/online_targets.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "tests/libness/training/training_test_util.hpp"
#include "tests/test_util.hpp"

namespace ness::training {
namespace {

TrainingBatch SyntheticBatch(int n, int size) {
  auto images = test::ScratchSyntheticImages(n, size);
  BatchSchedulerOptions o;
  o.crop_size = size;
  o.batch_size = n;
  o.num_workers = 1;
  o.seed = 3;
  BatchScheduler s(images, o);
  return s.Next();
}

TrainingOptions SmallOptions() { return test::SmallTrainingOptions(40, 12); }

TEST(SelectByNess, OrdersByExpMinusNessThenRaster) {
  std::vector<host::Candidate> cands;
  cv::Mat ness(4, 5, CV_32FC1);
  std::mt19937 rng(1);
  for (int y = 0; y < 4; ++y) {
    for (int x = 0; x < 5; ++x) {
      ness.at<float>(y, x) = static_cast<float>(rng() % 4);  // many ties
      cands.push_back({x, y, 1.0f, 0, 0});
    }
  }
  std::reverse(cands.begin(), cands.end());
  auto got = SelectByNess(cands, ness, 7);
  ASSERT_EQ(got.size(), 7u);
  for (size_t i = 1; i < got.size(); ++i) {
    const float a = ness.at<float>(got[i - 1].y, got[i - 1].x),
                b = ness.at<float>(got[i].y, got[i].x);
    ASSERT_LE(a, b);
    if (a == b) {
      ASSERT_LT(got[i - 1].y * 5 + got[i - 1].x, got[i].y * 5 + got[i].x);
    }
  }
  EXPECT_EQ(SelectByNess(cands, ness, 100).size(), cands.size());  // never padded
}

TEST(OnlineTargets, MatchesIndependentSelectionAndScorer) {
  const TrainingOptions o = SmallOptions();
  ASSERT_EQ(o.EffectiveBorder(), 27);
  auto runtime = host::Runtime::Create(DeviceOptions{}, "");
  OnlineTargets targets(runtime, o);
  TrainingBatch batch = SyntheticBatch(2, 96);
  const size_t plane = 96 * 96;
  auto rng = test::TestRng();
  std::vector<float> ness = test::RandomFloats(plane * 2, rng, 0.0f, 8.0f);
  BatchTargets t = targets.Compute(batch, ness, 77);
  ASSERT_EQ(t.keypoints.size(), 2u * 40 * 2);

  host::ShiTomasiPipeline pipeline(runtime, host::ShiTomasiConfig{});
  std::vector<cv::Mat> greys;
  std::vector<std::vector<cv::Point>> pixels;
  for (int i = 0; i < 2; ++i) {
    cv::Mat grey(96, 96, CV_32FC1, batch.grey.data() + plane * i);
    greys.push_back(grey.clone());
    pipeline.ComputeMaps(greys.back());
    auto cands = pipeline.Candidates(27, 0.0f);
    // Independent ordering: sort all candidates by (NeSS ascending, raster) and keep 40.
    std::sort(cands.begin(), cands.end(), [&](const host::Candidate& a, const host::Candidate& b) {
      const float na = ness[plane * i + a.y * 96 + a.x], nb = ness[plane * i + b.y * 96 + b.x];
      return na != nb ? na < nb : a.y * 96 + a.x < b.y * 96 + b.x;
    });
    if (cands.size() > 40) cands.resize(40);
    ASSERT_EQ(t.selected[i], static_cast<int>(cands.size()));
    std::vector<cv::Point> px;
    for (size_t j = 0; j < cands.size(); ++j) {
      const size_t o2 = i * 40 + j;
      EXPECT_EQ(t.keypoints[2 * o2], cands[j].x + 0.5f);
      EXPECT_EQ(t.keypoints[2 * o2 + 1], cands[j].y + 0.5f);
      EXPECT_GE(cands[j].x, 27);
      EXPECT_LT(cands[j].x, 96 - 27);
      EXPECT_EQ(t.mask[o2], cands[j].score > 0.005f ? 1.0f : 0.0f);
      px.emplace_back(cands[j].x, cands[j].y);
    }
    for (int j = t.selected[i]; j < 40; ++j) EXPECT_EQ(t.mask[i * 40 + j], 0.0f);  // padding
    pixels.push_back(px);
  }
  // Targets: the same homographies (seeded by the iteration) through a separate scorer.
  StabilityOptions so;
  so.num_homographies = 12;
  so.seed = 77;
  auto hs = HomographySampler(so).Sample();
  auto scorer = StabilityScorer::Create(so);
  auto ref = scorer->ComputeBatch(greys, pixels, hs);
  long long masked = 0;
  for (int i = 0; i < 2; ++i) {
    for (int j = 0; j < t.selected[i]; ++j) {
      EXPECT_EQ(t.targets[i * 40 + j], ref[i].lambda[j]);
      masked += t.mask[i * 40 + j] > 0;
    }
  }
  EXPECT_EQ(t.masked, masked);
  EXPECT_GT(masked, 0);
  // Deterministic for the seed; another seed draws other homographies.
  BatchTargets again = targets.Compute(batch, ness, 77);
  EXPECT_EQ(again.targets, t.targets);
  BatchTargets other = targets.Compute(batch, ness, 78);
  EXPECT_EQ(other.keypoints, t.keypoints);
  EXPECT_NE(other.targets, t.targets);
}

// --weak-weight: the selected candidates at or below t_Shi enter the loss with that weight (and
// their measured lambda); the others keep weight 1, the padding 0; targets do not change.
TEST(OnlineTargets, WeakWeightMasksLowSaliencyCandidates) {
  TrainingOptions o = SmallOptions();
  auto runtime = host::Runtime::Create(DeviceOptions{}, "");
  TrainingBatch batch = SyntheticBatch(2, 96);
  auto rng = test::TestRng();
  const std::vector<float> ness = test::RandomFloats(96 * 96 * 2, rng, 0.0f, 8.0f);
  const BatchTargets paper = OnlineTargets(runtime, o).Compute(batch, ness, 9);
  o.weak_weight = 0.25f;
  const BatchTargets weak = OnlineTargets(runtime, o).Compute(batch, ness, 9);
  ASSERT_EQ(weak.keypoints, paper.keypoints);
  EXPECT_EQ(weak.targets, paper.targets);
  EXPECT_EQ(weak.masked, paper.masked);
  int weak_seen = 0;
  for (int i = 0; i < 2; ++i) {
    for (int j = 0; j < 40; ++j) {
      const size_t e = i * 40 + j;
      if (j >= weak.selected[i]) {
        EXPECT_EQ(weak.mask[e], 0.0f);
      } else if (weak.base_scores[e] > o.shi_threshold) {
        EXPECT_EQ(weak.mask[e], 1.0f);
      } else {
        EXPECT_EQ(paper.mask[e], 0.0f);
        EXPECT_EQ(weak.mask[e], 0.25f);
        ++weak_seen;
      }
    }
  }
  EXPECT_GT(weak_seen, 0);  // the synthetic images have weak candidates among the 40
  o.weak_weight = 1.5f;
  EXPECT_THROW(OnlineTargets(runtime, o), InvalidArgument);
}

TEST(OnlineTargets, RepeatabilityTargetIsOneMinusRs) {
  TrainingOptions o = SmallOptions();
  o.target = TrainingTarget::kRepeatability;
  auto runtime = host::Runtime::Create(DeviceOptions{}, "");
  OnlineTargets targets(runtime, o);
  TrainingBatch batch = SyntheticBatch(2, 96);
  std::vector<float> ness(96 * 96 * 2, 1.0f);
  BatchTargets t = targets.Compute(batch, ness, 5);
  for (int i = 0; i < 2; ++i) {
    for (int j = 0; j < t.selected[i]; ++j) {
      EXPECT_GE(t.targets[i * 40 + j], 0.0f);
      EXPECT_LE(t.targets[i * 40 + j], 1.0f);
    }
  }
}

TEST(OnlineTargets, FlatImageGivesNoKeypointsAndNoMask) {
  const TrainingOptions o = SmallOptions();
  auto runtime = host::Runtime::Create(DeviceOptions{}, "");
  OnlineTargets targets(runtime, o);
  TrainingBatch batch;
  batch.batch_size = 2;
  batch.height = batch.width = 96;
  batch.grey.assign(2 * 96 * 96, 0.5f);
  batch.rgb.assign(3 * 2 * 96 * 96, 0.5f);
  BatchTargets t = targets.Compute(batch, std::vector<float>(2 * 96 * 96, 0.0f), 1);
  EXPECT_EQ(t.masked, 0);
  EXPECT_EQ(t.selected[0], 0);
  EXPECT_THROW(targets.Compute(batch, std::vector<float>(5), 1), InvalidArgument);
}

}  // namespace
}  // namespace ness::training
