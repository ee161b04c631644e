// SPDX-License-Identifier: MIT
// The relative-pose protocol over a pair list, behind `ness eval pose` (docs/evaluation.md
// sections 4-8): features of every (image, rotation) in parallel (ExtractPoseFeatures, with the
// optional HDF5 cache), then matching and F (OpenCV USAC) or E (OpenGV) estimation per pair, also
// in parallel (EvaluatePosePair: a pair whose estimation fails counts as 180 degrees), summarised
// into an EvalResult; or, for tuning, the ratio and threshold sweeps of TunePose on the same
// features.
#pragma once

#include <string>

#include "ness/eval/eval_features.hpp"
#include "ness/eval/eval_result.hpp"
#include "ness/eval/pose_eval.hpp"
#include "ness/eval/pose_pairs.hpp"
#include "ness/eval/pose_tune.hpp"
#include "ness/progress.hpp"

namespace ness {

struct PoseProtocolOptions {
  std::string pairs;                      // the list: SuperGlue pairs text or a CSV layout
  std::string root;                       // dataset root; "" = the list's folder
  PoseLayout layout = PoseLayout::kAuto;  // kAuto: DetectPoseLayout
  // The estimation settings. eval.match.num_threads is set to 1 (pairs run in parallel) and
  // eval.pixel_offset to `pixel_offset` when that is >= 0, else to 0 for the pairs text and 0.5
  // for the CSV layouts.
  PoseEvalOptions eval;
  double pixel_offset = -1;
  FeatureOptions features;    // used as given (model and thresholds already resolved)
  std::string cache;          // HDF5 feature cache ("" = none)
  int num_threads = 0;        // 0 = all cores
  int limit = 0;              // > 0: only the first `limit` pairs
  std::string method;         // "" = "<detector>+<descriptor>"
  std::string dataset;        // "" = the list file's stem
  ProgressCallback progress;  // progress lines; empty: none
};

// The result file of `ness eval pose`: summaries and curves (SummarizePose), the parameters that
// produced them, timings and versions. Throws InvalidArgument (options), IoError (list, images,
// cache).
EvalResult EvaluatePoseProtocol(const PoseProtocolOptions& options);

struct PoseProtocolTuning {
  PoseEvalOptions tuned;  // eval with the chosen ratio and threshold
  PoseTuningTrace trace;
  size_t num_pairs = 0;
  std::string method, dataset;  // as in the result of EvaluatePoseProtocol
};

// The ratio, then threshold, sweeps of TunePose (docs/evaluation.md section 8) on these
// (validation) pairs. Throws as EvaluatePoseProtocol.
PoseProtocolTuning TunePoseProtocol(const PoseProtocolOptions& options);

}  // namespace ness
