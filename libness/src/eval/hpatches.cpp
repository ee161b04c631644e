// SPDX-License-Identifier: MIT
// HPatches folders and pair lists (ness/eval/hpatches.hpp): scanning, CSV parsing with errors that
// name the file and the line, and homography files.
#include "ness/eval/hpatches.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <map>
#include <sstream>

#include "ness/error.hpp"
#include "ness/eval/eval_result.hpp"

#include "base/io/atomic_file.hpp"
#include "base/util/csv.hpp"
#include "libness/src/eval/numbers_text.hpp"

namespace ness {
namespace {

namespace fs = std::filesystem;

std::string Resolve(const std::string& root, const std::string& rel) {
  fs::path p(rel);
  return p.is_absolute() ? p.string() : (fs::path(root) / p).lexically_normal().string();
}

std::string Relative(const std::string& root, const std::string& path) {
  return fs::path(path).lexically_relative(fs::path(root)).generic_string();
}

}  // namespace

std::vector<HomographyPair> ScanHPatchesFolder(const std::string& root) {
  std::error_code ec;
  if (!fs::is_directory(root, ec)) throw IoError(root + ": not a directory");
  std::vector<std::string> scenes;
  for (const auto& e : fs::directory_iterator(root)) {
    if (e.is_directory()) scenes.push_back(e.path().filename().string());
  }
  std::sort(scenes.begin(), scenes.end());
  std::vector<HomographyPair> pairs;
  std::vector<std::string> missing;
  for (const auto& scene : scenes) {
    const fs::path dir = fs::path(root) / scene;
    std::string ext;
    for (const char* x : {"ppm", "png", "jpg"}) {
      if (fs::exists(dir / (std::string("1.") + x))) {
        ext = x;
        break;
      }
    }
    if (ext.empty()) continue;
    for (int j = 2; j <= 6; ++j) {
      const fs::path img = dir / (std::to_string(j) + "." + ext);
      const fs::path h = dir / ("H_1_" + std::to_string(j));
      const bool have_img = fs::exists(img), have_h = fs::exists(h);
      if (!have_img) missing.push_back(img.string());
      if (!have_h) missing.push_back(h.string());
      if (!have_img || !have_h) continue;
      HomographyPair p;
      p.scene = scene;
      p.image1 = (dir / ("1." + ext)).string();
      p.image2 = img.string();
      p.homography = h.string();
      p.illumination = !scene.empty() && scene[0] == 'i';
      pairs.push_back(p);
    }
  }
  if (!missing.empty()) {
    std::string list;
    for (size_t i = 0; i < missing.size() && i < 5; ++i) list += (i ? ", " : "") + missing[i];
    if (missing.size() > 5) list += " and " + std::to_string(missing.size() - 5) + " more";
    throw IoError(root +
                  ": incomplete HPatches sequences (each needs 1..6.<ext> and H_1_2.."
                  "H_1_6), missing: " +
                  list);
  }
  if (pairs.empty()) throw IoError(root + ": no HPatches sequence (<seq>/1.ppm with H_1_<j>)");
  return pairs;
}

std::vector<HomographyPair> ReadHomographyPairList(const std::string& csv_path,
                                                   const std::string& root) {
  std::ifstream in(csv_path);
  if (!in) throw IoError(csv_path + ": cannot open pair list");
  std::string line;
  int line_no = 0;
  std::map<std::string, size_t> col;
  size_t num_cols = 0;
  std::vector<HomographyPair> pairs;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const auto fields = util::SplitCsvLine(line);
    const std::string where = csv_path + ":" + std::to_string(line_no) + ": ";
    if (col.empty()) {
      for (size_t i = 0; i < fields.size(); ++i) col[fields[i]] = i;
      for (const char* need : {"scene_name", "image1", "image2", "h1"}) {
        if (!col.count(need))
          throw IoError(where + "header lacks the column '" + need +
                        "' (expected: ,scene_name,image1,image2,h1,h2)");
      }
      num_cols = fields.size();
      continue;
    }
    if (fields.size() != num_cols) {
      throw IoError(where + "expected " + std::to_string(num_cols) +
                    " comma-separated fields, got " + std::to_string(fields.size()));
    }
    HomographyPair p;
    p.scene = fields[col["scene_name"]];
    const std::string i1 = fields[col["image1"]], i2 = fields[col["image2"]], h = fields[col["h1"]];
    if (p.scene.empty() || i1.empty() || i2.empty() || h.empty())
      throw IoError(where + "empty scene_name, image1, image2 or h1 field");
    p.image1 = Resolve(root, i1);
    p.image2 = Resolve(root, i2);
    p.homography = Resolve(root, h);
    p.illumination = p.scene[0] == 'i';
    pairs.push_back(p);
  }
  if (col.empty()) throw IoError(csv_path + ": empty pair list (no header line)");
  return pairs;
}

void WriteHomographyPairList(const std::string& csv_path,
                             const std::string& root,
                             const std::vector<HomographyPair>& pairs) {
  std::ostringstream out;
  out << ",scene_name,image1,image2,h1,h2\n";
  for (size_t i = 0; i < pairs.size(); ++i) {
    const auto& p = pairs[i];
    const std::string h = Relative(root, p.homography);
    out << i << "," << p.scene << "," << Relative(root, p.image1) << "," << Relative(root, p.image2)
        << "," << h << "," << h << "\n";
  }
  io::WriteFileAtomic(csv_path, out.str());
}

cv::Matx33d ReadHomographyFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw IoError(path + ": cannot open homography file");
  const std::vector<double> v = eval_internal::ReadNumbersText(in, path, true);
  if (v.size() != 9)
    throw IoError(path + ": expected 9 numbers (a 3x3 homography), found " +
                  std::to_string(v.size()));
  cv::Matx33d h(v.data());
  if (std::abs(cv::determinant(h)) < 1e-12) throw IoError(path + ": singular homography");
  return h;
}

void WriteHomographyFile(const std::string& path, const cv::Matx33d& h) {
  std::ostringstream out;
  out << std::setprecision(17);
  for (int r = 0; r < 3; ++r) out << h(r, 0) << " " << h(r, 1) << " " << h(r, 2) << "\n";
  io::WriteFileAtomic(path, out.str());
}

}  // namespace ness
