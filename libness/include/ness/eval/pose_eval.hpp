// SPDX-License-Identifier: MIT
// The relative-pose protocol on one pair and over a list (docs/evaluation.md sections 4-7): match
// the features of the two images (ness::MatchDescriptors), estimate the pose with the chosen
// estimator, and measure rotation / translation errors against the ground truth. Estimation
// failures and exceptions count as 180 degrees; pairs are never dropped.
#pragma once

#include <string>
#include <vector>

#include "ness/eval/eval_features.hpp"
#include "ness/eval/eval_result.hpp"
#include "ness/eval/pose.hpp"
#include "ness/eval/pose_metrics.hpp"
#include "ness/eval/pose_pairs.hpp"
#include "ness/matching.hpp"
#include "ness/progress.hpp"

namespace ness {

enum class PoseEstimator { kFundamental, kEssential };

// "fundamental", "essential" and the inverse (InvalidArgument otherwise).
std::string ToString(PoseEstimator estimator);
PoseEstimator ParsePoseEstimator(const std::string& name);

struct PoseEvalOptions {
  PoseEstimator estimator = PoseEstimator::kFundamental;
  FundamentalOptions fundamental;
  EssentialOptions essential;
  MatchOptions match;  // ratio: IMC-PT NeSS-ST 0.99, ScanNet 0.90
  // Added to both coordinates of every feature point (OpenCV convention, integer pixel centres)
  // before estimation, to express points in the frame the intrinsics use: 0 for K in OpenCV's
  // convention (SuperGlue pairs files, `ness make-benchmark pose`), 0.5 for the authors' IMC-PT,
  // MegaDepth and ScanNet protocol (their keypoints carry the +0.5 pixel-centre offset).
  double pixel_offset = 0.0;
  int max_threshold_deg = 10;

  bool Check(std::string* error) const;
};

struct PosePairResult {
  bool success = false;
  std::string failure;  // "" on success
  PoseError error;      // 180 / 180 on failure
  int num_matches = 0;
  int num_inliers = 0;
  double match_seconds = 0;
  double estimate_seconds = 0;
};

// Features in the stored (unrotated) image frame, OpenCV convention. Never throws for problems of
// the data (they become a failure); throws InvalidArgument for invalid options.
PosePairResult EvaluatePosePair(const Features& features0,
                                const Features& features1,
                                const PosePair& pair,
                                const PoseEvalOptions& options);

// The same with the matches given (index1 into features0, index2 into features1), e.g. from
// MatchFromNeighbors while sweeping the ratio; match_seconds stays 0.
PosePairResult EvaluatePoseFromMatches(const Features& features0,
                                       const Features& features1,
                                       const std::vector<Match>& matches,
                                       const PosePair& pair,
                                       const PoseEvalOptions& options);

// Fills num_pairs, num_failures, summaries r_maa / t_maa and curves r_acc / t_acc (split "all"
// plus one split per non-empty PosePair::category, e.g. ScanNet's frame intervals), and
// summaries "num_inliers" / "num_matches" (means over all pairs). results[i] belongs to pairs[i].
void SummarizePose(const std::vector<PosePairResult>& results,
                   const std::vector<PosePair>& pairs,
                   int max_threshold_deg,
                   EvalResult* out);

// One image of a pose list: path relative to a root, and the quarter turns applied before
// detection (PosePair::rot0 / rot1).
struct PoseImage {
  std::string path;
  int rotation = 0;
};

struct PoseFeatureOptions {
  FeatureOptions features;
  std::string root;           // images are read from root / PoseImage::path
  std::string cache_path;     // HDF5 feature cache ("" = none): loaded first, written per image
  int num_threads = 0;        // 0 = all cores; one FeatureExtractor per thread
  ProgressCallback progress;  // progress and cache status; empty: none

  bool Check(std::string* error) const;
};

struct PoseFeatureSet {
  std::vector<Features> features;       // one per image, in the stored (unrotated) frame
  std::vector<double> extract_seconds;  // per image; 0 for cache hits
  int cache_hits = 0;
  int extracted = 0;
  double wall_seconds = 0;
};

// Features of every image (rotated by PoseImage::rotation before detection, points mapped back).
// With a cache, images already in it are loaded, the others extracted and stored one at a time,
// so an interrupted run resumes where it stopped. Throws IoError (unreadable image, cache of
// another signature) / InvalidArgument.
PoseFeatureSet ExtractPoseFeatures(const std::vector<PoseImage>& images,
                                   const PoseFeatureOptions& options);

// Maps a point of the image rotated by `quarter_turns` counter-clockwise quarter turns
// (np.rot90 / cv::ROTATE_90_COUNTERCLOCKWISE) back to the unrotated image of size
// width x height (OpenCV convention).
cv::Point2f UnrotatePoint(const cv::Point2f& p, int quarter_turns, int width, int height);

}  // namespace ness
