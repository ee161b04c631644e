// SPDX-License-Identifier: MIT
// Hyper-parameter tuning of the relative-pose protocol (docs/evaluation.md section 8): on a
// validation list, sweep the Lowe ratio with the current inlier threshold, keep the argmax of R-mAA
// + t-mAA (first on ties), then sweep the inlier threshold with that ratio. The nearest-neighbour
// searches of each pair run once; every grid point re-matches and re-estimates every pair.
#pragma once

#include <vector>

#include "ness/eval/eval_features.hpp"
#include "ness/eval/pose_eval.hpp"
#include "ness/progress.hpp"

namespace ness {

struct PoseTuningTrace {
  std::vector<double> ratio_grid, ratio_r_maa, ratio_t_maa;
  std::vector<double> threshold_grid, threshold_r_maa, threshold_t_maa;
  double best_ratio = 0, best_threshold = 0;
  double best_r_maa = 0, best_t_maa = 0;  // at the chosen (ratio, threshold)
};

struct PoseTuningOptions {
  std::vector<double> ratio_grid;      // each in (0, 1]; empty = the default of the estimator
  std::vector<double> threshold_grid;  // pixels, each > 0; empty = the default of the estimator
  int num_threads = 0;                 // 0 = hardware concurrency
  ProgressCallback progress;           // one line per grid point; empty: none
};

// The grids of docs/evaluation.md section 8: fundamental (IMC-PT) ratio 0.93..1.00 step 0.01,
// threshold 0.5..1.7 px step 0.1; essential (ScanNet) ratio 0.85..1.00 step 0.01, threshold
// 0.6..3.6 px step 0.2.
std::vector<double> DefaultPoseRatioGrid(PoseEstimator estimator);
std::vector<double> DefaultPoseThresholdGrid(PoseEstimator estimator);

// features0[i] / features1[i] are the features of pairs[i] (stored frame, OpenCV convention).
// Returns `options` with match.ratio and the estimator's threshold_px set to the chosen values.
// Throws InvalidArgument on empty or mismatched inputs, invalid options or grids.
PoseEvalOptions TunePose(const std::vector<PosePair>& pairs,
                         const std::vector<const Features*>& features0,
                         const std::vector<const Features*>& features1,
                         const PoseEvalOptions& options,
                         const PoseTuningOptions& tuning,
                         PoseTuningTrace* trace = nullptr);

}  // namespace ness
