// SPDX-License-Identifier: MIT
// The HPatches homography protocol (docs/evaluation.md section 3) over a list of pairs: features
// (optionally cached in HDF5, resumable), matching, MMA / repeatability at 1..10 px, the
// localisation error, RANSAC homography and corner-error accuracy at 1..5 px with its mAA,
// overall / illumination / viewpoint. Pairs run in parallel threads; a pair whose processing
// throws is a failure (corner error +inf, MMA and repeatability 0, no localisation error),
// never dropped.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "ness/eval/eval_features.hpp"
#include "ness/eval/eval_result.hpp"
#include "ness/eval/homography_metrics.hpp"
#include "ness/eval/hpatches.hpp"
#include "ness/progress.hpp"

namespace ness {

struct HomographyEvalOptions {
  FeatureOptions features;
  // Lowe ratio for the homography estimate (tuned; NeSS-ST: 0.99). MMA uses classical_ratio.
  double ratio = 0.99;
  double classical_ratio = 1.0;    // the authors' classical setting (mutual NN)
  HomographyRansacOptions ransac;  // threshold: tuned (NeSS-ST: 5.4 px)
  // A keypoint is correctly re-detected for the localisation error when its nearest image-2
  // keypoint is within this many px of its true warp (SuperPoint's HPatches table: 3). > 0.
  double localization_threshold = 3.0;
  int num_threads = 0;        // 0 = hardware concurrency
  std::string cache_path;     // HDF5 feature cache ("" = none)
  std::string dataset;        // name written to the result ("" = "hpatches")
  ProgressCallback progress;  // progress lines; empty: none

  bool Check(std::string* error) const;
};

// Per-image features of every image of `pairs`, keyed by image path. Reads images with
// cv::imread (IoError naming the file when unreadable).
struct FeatureSet {
  std::vector<std::string> keys;
  std::vector<Features> features;
  double extract_seconds = 0;  // wall time of the extraction (0 for cache hits)
  int cache_hits = 0;
  const Features& Get(const std::string& key) const;
};
FeatureSet ExtractFeatures(const std::vector<HomographyPair>& pairs,
                           const HomographyEvalOptions& options);

// Runs the protocol. Result: protocol "homography", method "<detector>+<descriptor>",
// summaries h_maa, localization_error (px: the mean over the pairs with at least one correctly
// re-detected keypoint of each pair's mean error; null when no pair has one) and
// localization_error_excluded (the number of pairs without one, left out of that mean), curves
// h_acc / mma / repeatability, each with splits all / illumination / viewpoint. Parameters:
// the options and the detector's effective settings (FeatureOptions::EffectiveSettings).
EvalResult EvaluateHomography(const std::vector<HomographyPair>& pairs,
                              const HomographyEvalOptions& options);

// Tuning (docs/evaluation.md section 8): with the features extracted once, sweep the Lowe ratio
// over ratio_grid with the current threshold, keep the argmax of H-mAA (first on ties), then sweep
// the threshold over threshold_grid with that ratio. Returns the options with both values set.
struct TuningTrace {
  std::vector<double> ratio_grid, ratio_maa;
  std::vector<double> threshold_grid, threshold_maa;
  double best_ratio = 0, best_threshold = 0, best_maa = 0;
};
HomographyEvalOptions TuneHomography(const std::vector<HomographyPair>& pairs,
                                     const HomographyEvalOptions& options,
                                     const std::vector<double>& ratio_grid,
                                     const std::vector<double>& threshold_grid,
                                     TuningTrace* trace);
// The grids used by `ness eval homography --tune`: ratio 0.85..1.00 step 0.01; threshold
// 1.0..8.0 px step 0.2 (the authors publish no HPatches grid, docs/evaluation.md section 8; this
// brackets the tuned 5.4 / 6.0).
std::vector<double> DefaultRatioGrid();
std::vector<double> DefaultThresholdGrid();

}  // namespace ness
