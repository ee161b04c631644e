// SPDX-License-Identifier: MIT
// HPatches-layout datasets (docs/evaluation.md section 3.1): a folder of sequences
// <seq>/1.ppm .. 6.ppm with H_1_2 .. H_1_6, or a pair list in the authors' CSV columns
// (unnamed index, scene_name, image1, image2, h1, h2; paths relative to the dataset root).
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace ness {

struct HomographyPair {
  std::string scene;   // e.g. "i_ajuntament"
  std::string image1;  // path as resolved against the root
  std::string image2;
  std::string homography;     // file holding H (image 1 -> image 2), 3 x 3 numbers
  bool illumination = false;  // scene name starts with 'i'
};

// Every <seq>/1.<ext> -> <seq>/<j>.<ext> with its H_1_<j>, j = 2..6, sequences in name order
// (a folder without 1.<ext> is no sequence). ext: ppm, png or jpg (the first present). Throws
// IoError when root is not a directory or holds no sequence, and when a sequence lacks an image
// <j>.<ext> or a homography H_1_<j> (naming the missing files): a benchmark with pairs silently
// dropped would give other numbers.
std::vector<HomographyPair> ScanHPatchesFolder(const std::string& root);

// Reads a pair CSV. The header must name scene_name, image1, image2 and h1 (any order; extra
// columns such as the index and h2 are ignored). Throws IoError naming the file and the line
// for a missing file, a missing column, a wrong number of fields or an empty field.
std::vector<HomographyPair> ReadHomographyPairList(const std::string& csv_path,
                                                   const std::string& root);

// Writes pairs as the authors' CSV (index, scene_name, image1, image2, h1, h2), paths relative to
// root. Atomic. Throws IoError.
void WriteHomographyPairList(const std::string& csv_path,
                             const std::string& root,
                             const std::vector<HomographyPair>& pairs);

// Reads a 3x3 homography written as 9 whitespace-separated numbers (3 lines in HPatches).
// Throws IoError naming the file (and line) when it cannot be read, has other than 9 numbers,
// a non-number or a singular matrix.
cv::Matx33d ReadHomographyFile(const std::string& path);
void WriteHomographyFile(const std::string& path, const cv::Matx33d& h);

}  // namespace ness
