// SPDX-License-Identifier: MIT
// `ness make-lists`: regenerates the pose pair lists of IMC-PT, MegaDepth and ScanNet from a copy
// of the dataset on disk with the documented rules (docs/evaluation.md sections 5.1, 6 and 7.1) and
// a fixed seed, so that two users with the same data get the same lists. Output: the authors' CSV
// columns, which `ness eval pose` reads (ness/eval/pose_pairs.hpp).
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace ness {

struct MakeListsOptions {
  std::string dataset;              // "imcpt", "megadepth" or "scannet"
  std::string root;                 // the dataset copy; every path in the list is relative to it
  std::string split = "test";       // "test" or "val" (MegaDepth: "test" only)
  std::vector<std::string> scenes;  // empty = the split's scenes (DefaultListScenes)
  uint64_t seed = 0;                // sampling seed (MegaDepth, ScanNet)
  // Samples: MegaDepth pairs per scene (default 200); ScanNet first frames per interval (default
  // 74 for test, 9 for val). -1 = default.
  int samples = -1;
  double min_visibility = 0.1;  // IMC-PT test: keep a pair iff vis1 > v and vis2 > v (strict)
  double min_overlap = 0.5;     // MegaDepth: overlap_matrix in [min, max] (inclusive)
  double max_overlap = 1.0;
  std::vector<int> intervals = {10, 30, 60};  // ScanNet frame gaps, sampled in this order

  bool Check(std::string* error) const;
};

// A pair list ready to be written: header (first column "" = the pandas index) and rows.
struct PairList {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;  // without the index column
  std::map<std::string, int> pairs_per_scene;
  int calibration_files_written = 0;
};

// The scenes used when MakeListsOptions::scenes is empty: IMC-PT val (3) / test (8), MegaDepth
// test (45), ScanNet: the lines of <root>/scannetv2_<split>.txt when present, else every folder
// of <root>/scans_test (test) or <root>/scans (val), sorted.
std::vector<std::string> DefaultListScenes(const MakeListsOptions& options);

// Builds the list. Layouts read under root (per scene):
//  IMC-PT val:  <s>/set_100/new-vis-pairs/keys-th-0.1.npy (string array "<name1>-<name2>"), with
//               images <s>/set_100/images/<n>.jpg, calibration <s>/set_100/calibration/
//               calibration_<n>.h5 (must exist), depth <s>/set_100/depth_maps/<n>.h5.
//  IMC-PT test: <s>/dense/sparse/{images,cameras}.bin (COLMAP), <s>/dense/stereo/
//               pairs-dilation-0.00-fixed2.h5 (deepdish: a pickled dict {(id1, id2): [bbox1,
//               bbox2, vis1, vis2, n]}) and imw-2020-test/<s>/ (the test image names); writes the
//               calibration files <s>/dense/calibration/<stem>.h5 (R, T, K) from the model.
//  MegaDepth:   scene_info/<s>.npz (D2-Net: image_paths, depth_paths, intrinsics, poses,
//               overlap_matrix); every (i, j), i != j, with overlap in range and both images
//               posed is a candidate; `samples` drawn without replacement (all when fewer);
//               writes Undistorted_SfM/<s>/data/<stem>.npz ({extrinsics 4x4, intrinsics 3x3}).
//  ScanNet:     scans_test/<s>/pose/<n>.txt (or scans/ for val); per interval d: first frames
//               drawn without replacement from frames[:-d] minus those drawn for earlier
//               intervals; second frame n + d; pairs with a missing or non-finite pose dropped.
// Rows are sorted per scene (and interval) by frame / image index. Throws IoError naming the
// file on missing or malformed input, InvalidArgument on invalid options.
PairList MakePairList(const MakeListsOptions& options);

// Writes the list as CSV (index column first) through a temporary file + rename.
void WritePairListCsv(const std::string& path, const PairList& list);

}  // namespace ness
