// SPDX-License-Identifier: MIT
// Image pairs with ground-truth relative pose for `ness eval pose` (docs/evaluation.md sections 4.1
// and 5-7): the SuperGlue / LoFTR text format (`name0 name1 rot0 rot1 K0(9) K1(9) T_0to1(16)`,
// row-major, x1 = R x0 + t) and the authors' CSV lists of IMC-PT (calibration HDF5: R, T, K),
// MegaDepth (calibration .npy: pickled dict {extrinsics 4x4, intrinsics 3x3}, or .npz / plain
// arrays) and ScanNet (pose txt camera->world, intrinsic/intrinsic_color.txt).
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "ness/eval/pose.hpp"

namespace ness {

enum class PoseLayout { kAuto, kPairsText, kImcPt, kMegaDepth, kScanNet };

// "auto", "pairs", "imcpt", "megadepth", "scannet" and the inverse (InvalidArgument otherwise).
std::string ToString(PoseLayout layout);
PoseLayout ParsePoseLayout(const std::string& name);

struct PosePair {
  std::string scene;     // scene_name column; "" for the text format
  std::string category;  // ScanNet: the frame interval ("10", "30", "60"); "" otherwise
  std::string image0;    // path relative to the root
  std::string image1;
  int rot0 = 0;  // quarter turns (counter-clockwise, as np.rot90) applied before detection
  int rot1 = 0;
  cv::Matx33d K0 = cv::Matx33d::eye();  // intrinsics in the frame of the stored image
  cv::Matx33d K1 = cv::Matx33d::eye();
  RelativePose T_0to1;  // x1 = R x0 + t (t not normalised)
};

// The layout of a list file: .txt -> pairs text; .csv -> by columns and calibration file
// extension (frame_interval -> ScanNet, .h5 -> IMC-PT, .npy/.npz -> MegaDepth).
// Throws IoError naming the file when it cannot be read or recognised.
PoseLayout DetectPoseLayout(const std::string& list_path);

// Reads every pair of a list. root: the directory that relative paths (images, calibration) are
// resolved against; empty = the list file's directory. Throws IoError naming the file (and the
// line, for list files) on malformed content or unreadable calibration.
std::vector<PosePair> LoadPosePairs(const std::string& list_path,
                                    const std::string& root = "",
                                    PoseLayout layout = PoseLayout::kAuto);

// Writes pairs in the text format (17 significant digits), through a temporary file + rename.
void WritePosePairsText(const std::string& path, const std::vector<PosePair>& pairs);

// Ground truth from world->camera extrinsics: R = R1 R0^T, t = t1 - R1 R0^T t0.
RelativePose RelativeFromExtrinsics(const cv::Matx33d& R0,
                                    const cv::Vec3d& t0,
                                    const cv::Matx33d& R1,
                                    const cv::Vec3d& t1);

}  // namespace ness
