// SPDX-License-Identifier: MIT
// `ness eval sfm`: the real COLMAP (the `colmap` program, run headless) reconstructs scenes
// from our features, and the model is scored against reference poses (docs/evaluation.md section
// 9). Per scene: features of every reference image (FeatureExtractor: the detector, then one fixed
// descriptor) -> `colmap feature_importer` -> reference intrinsics written into the database ->
// `colmap exhaustive_matcher` -> `colmap mapper` with the intrinsics fixed -> the largest model,
// scored: registered images, 3D points, mean track length, reprojection error (COLMAP's per-point
// mean error: mean weighted by track length, and median over points), and camera rotation /
// centre errors after a similarity alignment to the reference (rotation from the cameras'
// orientations, then scale and shift from the centres: well-posed even when the centres lie on
// a line). The detector "colmap-sift" is COLMAP's own SIFT (`colmap feature_extractor`, at most
// k features), the baseline in the same pipeline.
//
// A scene is a folder with `images/` and a reference COLMAP text model (cameras.txt, images.txt)
// in `sparse/`, `sparse/0/`, `dslr_calibration_undistorted/` (ETH3D) or the folder itself; image
// names in images.txt are relative to `images/`. A root that is not a scene is a folder of scenes
// (its sub-folders that are scenes, in name order).
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "ness/eval/eval_features.hpp"
#include "ness/eval/eval_result.hpp"
#include "ness/progress.hpp"

namespace ness {

struct SfmEvalOptions {
  // Detector, k, descriptor (sift or rootsift: COLMAP needs 128-D), support size, model, device.
  // detector may also be "colmap-sift".
  FeatureOptions features;
  std::string colmap = "colmap";  // the COLMAP program (PATH is searched)
  // Where databases, feature files, logs and models go ("" = "<output>.work" chosen by the CLI;
  // the library requires it). Kept after the run for inspection.
  std::string work_dir;
  int num_threads = 0;  // COLMAP's threads (0 = all cores); 1 makes the mapper deterministic
  // COLMAP matcher settings (its defaults): Lowe ratio, max descriptor distance, cross check.
  double max_ratio = 0.8;
  double max_distance = 0.7;
  bool cross_check = true;
  int random_seed = 0;  // COLMAP's --random_seed
  std::string dataset;  // name in the result ("" = the root's folder name)
  // Called with a line of progress ("scene_000: mapping") when set.
  ProgressCallback progress;

  bool Check(std::string* error) const;
};

// The scene folders under `root` (root itself when it is a scene). Throws IoError when there are
// none, naming what was looked for.
std::vector<std::string> FindSfmScenes(const std::string& root);

// Runs the pipeline on every scene. Result: protocol "sfm", method "<detector>+<descriptor>" (or
// "colmap-sift"), summaries per split (each scene's name, and "all" = mean over the scenes that
// produced a model; registered_fraction averages over every scene): registered_fraction,
// registered_images, points3d, mean_track_length, reprojection_error_mean / _median (px),
// rotation_error_median / _max (degrees), centre_error_median / _max (reference units) and
// centre_error_rel_median / _max (divided by the largest distance between two reference
// centres). A scene without a model counts in num_failures. Throws IoError when COLMAP is missing
// or a scene is malformed, InvalidArgument on invalid options.
EvalResult EvaluateSfm(const std::string& root, const SfmEvalOptions& options);

}  // namespace ness
