// SPDX-License-Identifier: MIT
// Pose pair lists: the SuperGlue/LoFTR text format and the authors' IMC-PT / MegaDepth / ScanNet
// CSV lists with their calibration files (docs/evaluation.md sections 5.1, 6 and 7.1).
#include "ness/eval/pose_pairs.hpp"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "ness/error.hpp"

#include "base/io/atomic_file.hpp"
#include "base/util/csv.hpp"
#include "base/util/enum_names.hpp"
#include "libness/src/eval/pose/calibration_io.hpp"

namespace ness {
namespace {

namespace fs = std::filesystem;
using pose_internal::Calibration;

std::string Where(const std::string& path, int line) { return path + ":" + std::to_string(line); }

bool EndsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

struct CsvTable {
  std::map<std::string, size_t> columns;
  std::vector<std::vector<std::string>> rows;
  std::vector<int> line_numbers;
};

CsvTable ReadCsv(const std::string& path, const std::vector<std::string>& required) {
  std::ifstream in(path);
  if (!in) throw IoError("cannot open pair list '" + path + "'");
  CsvTable t;
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    auto cells = util::SplitCsvLine(line);
    if (t.columns.empty()) {
      for (size_t i = 0; i < cells.size(); ++i) {
        // Every row must have one field per header cell, and each column one index.
        if (!t.columns.emplace(cells[i], i).second) {
          throw IoError(Where(path, line_no) + ": header repeats column '" + cells[i] + "'");
        }
      }
      for (const auto& r : required) {
        if (!t.columns.count(r))
          throw IoError(Where(path, line_no) + ": header lacks column '" + r + "'");
      }
      continue;
    }
    if (cells.size() != t.columns.size()) {
      throw IoError(Where(path, line_no) + ": " + std::to_string(cells.size()) +
                    " fields, header has " + std::to_string(t.columns.size()));
    }
    t.rows.push_back(std::move(cells));
    t.line_numbers.push_back(line_no);
  }
  if (t.columns.empty()) throw IoError("pair list '" + path + "' is empty");
  return t;
}

std::string Resolve(const std::string& root, const std::string& rel) {
  return (fs::path(root) / rel).string();
}

std::vector<PosePair> LoadPairsText(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw IoError("cannot open pair list '" + path + "'");
  std::vector<PosePair> pairs;
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    const size_t first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    std::istringstream s(line);
    std::vector<std::string> tok;
    std::string x;
    while (s >> x) tok.push_back(x);
    if (tok.size() != 38) {
      throw IoError(Where(path, line_no) +
                    ": expected 38 fields (name0 name1 rot0 rot1 K0(9) K1(9) " +
                    "T_0to1(16)), found " + std::to_string(tok.size()));
    }
    std::vector<double> v;
    for (size_t i = 2; i < tok.size(); ++i) {
      char* end = nullptr;
      const double d = std::strtod(tok[i].c_str(), &end);
      if (end == tok[i].c_str() || *end != '\0' || !std::isfinite(d)) {
        throw IoError(Where(path, line_no) + ": field " + std::to_string(i + 1) + " '" + tok[i] +
                      "' is not a finite number");
      }
      v.push_back(d);
    }
    PosePair p;
    p.image0 = tok[0];
    p.image1 = tok[1];
    if (v[0] != std::floor(v[0]) || v[1] != std::floor(v[1])) {
      throw IoError(Where(path, line_no) + ": rot0/rot1 must be integers (quarter turns)");
    }
    // Reduced modulo 4 as doubles: an integer such as 1e300 does not fit an int.
    p.rot0 = static_cast<int>(std::fmod(std::fmod(v[0], 4.0) + 4.0, 4.0));
    p.rot1 = static_cast<int>(std::fmod(std::fmod(v[1], 4.0) + 4.0, 4.0));
    for (int k = 0; k < 9; ++k) {
      p.K0.val[k] = v[2 + k];
      p.K1.val[k] = v[11 + k];
    }
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) p.T_0to1.R(r, c) = v[20 + 4 * r + c];
      p.T_0to1.t[r] = v[20 + 4 * r + 3];
    }
    if (std::abs(cv::determinant(p.K0)) < 1e-12 || std::abs(cv::determinant(p.K1)) < 1e-12) {
      throw IoError(Where(path, line_no) + ": singular intrinsics matrix");
    }
    if (std::abs(cv::determinant(p.T_0to1.R) - 1.0) > 1e-3) {
      throw IoError(Where(path, line_no) + ": T_0to1 rotation block is not a rotation");
    }
    pairs.push_back(p);
  }
  return pairs;
}

// Reads the calibration of one CSV row, wrapping errors with the list file and line.
template <typename Fn>
Calibration Calib(const std::string& list, int line, Fn&& fn) {
  try {
    return fn();
  } catch (const IoError& e) {
    throw IoError(Where(list, line) + ": " + e.what());
  }
}

std::vector<PosePair> LoadCsv(const std::string& path, const std::string& root, PoseLayout layout) {
  std::vector<std::string> required = {"scene_name", "image1", "image2", "calib1", "calib2"};
  if (layout == PoseLayout::kScanNet) required.push_back("frame_interval");
  const CsvTable t = ReadCsv(path, required);
  auto col = [&](const std::vector<std::string>& row, const char* name) {
    return row[t.columns.at(name)];
  };
  std::vector<PosePair> pairs;
  std::map<std::string, cv::Matx33d> scannet_intrinsics;  // per scene directory
  std::map<std::string, Calibration> imcpt_calibrations;  // per calibration file
  for (size_t r = 0; r < t.rows.size(); ++r) {
    const auto& row = t.rows[r];
    const int line = t.line_numbers[r];
    PosePair p;
    p.scene = col(row, "scene_name");
    p.image0 = col(row, "image1");
    p.image1 = col(row, "image2");
    Calibration c[2];
    for (int k = 0; k < 2; ++k) {
      const std::string calib = Resolve(root, col(row, k == 0 ? "calib1" : "calib2"));
      if (layout == PoseLayout::kImcPt) {
        auto cached = imcpt_calibrations.find(calib);  // one read (and child check) per file
        if (cached == imcpt_calibrations.end()) {
          const Calibration read =
              Calib(path, line, [&] { return pose_internal::ReadImcPtCalibration(calib); });
          cached = imcpt_calibrations.emplace(calib, read).first;
        }
        c[k] = cached->second;
      } else if (layout == PoseLayout::kMegaDepth) {
        c[k] = Calib(path, line, [&] { return pose_internal::ReadMegaDepthCalibration(calib); });
      } else {
        c[k] = Calib(path, line, [&] {
          // pose txt: 4x4 camera->world; invert to world->camera.
          const auto m = pose_internal::ReadMatrixText(calib, 4, 4);
          for (double v : m) {
            if (!std::isfinite(v)) throw IoError("'" + calib + "': pose is not finite");
          }
          cv::Matx44d cw(m.data());
          const cv::Matx44d wc = cw.inv();
          Calibration out;
          for (int i = 0; i < 3; ++i) {
            for (int j = 0; j < 3; ++j) out.R(i, j) = wc(i, j);
            out.t[i] = wc(i, 3);
          }
          // intrinsic/intrinsic_color.txt of the scene: <scene>/pose/<n>.txt -> <scene>/intrinsic/.
          const std::string intr =
              (fs::path(calib).parent_path().parent_path() / "intrinsic" / "intrinsic_color.txt")
                  .string();
          auto it = scannet_intrinsics.find(intr);
          if (it == scannet_intrinsics.end()) {
            const auto k44 = pose_internal::ReadMatrixText(intr, 4, 4);
            cv::Matx33d K(k44[0], k44[1], k44[2], k44[4], k44[5], k44[6], k44[8], k44[9], k44[10]);
            it = scannet_intrinsics.emplace(intr, K).first;
          }
          out.K = it->second;
          return out;
        });
      }
    }
    if (layout == PoseLayout::kScanNet) p.category = col(row, "frame_interval");
    p.K0 = c[0].K;
    p.K1 = c[1].K;
    p.T_0to1 = RelativeFromExtrinsics(c[0].R, c[0].t, c[1].R, c[1].t);
    pairs.push_back(p);
  }
  return pairs;
}

constexpr util::EnumName<PoseLayout> kLayoutNames[] = {
    {PoseLayout::kAuto, "auto"},
    {PoseLayout::kPairsText, "pairs"},
    {PoseLayout::kImcPt, "imcpt"},
    {PoseLayout::kMegaDepth, "megadepth"},
    {PoseLayout::kScanNet, "scannet"},
};

}  // namespace

std::string ToString(PoseLayout layout) { return util::NameOf(kLayoutNames, layout, "unknown"); }

PoseLayout ParsePoseLayout(const std::string& name) {
  if (const auto layout = util::ValueNamed(kLayoutNames, name)) return *layout;
  throw InvalidArgument("unknown pose list layout '" + name +
                        "' (valid: " + util::NameList(kLayoutNames) + ")");
}

PoseLayout DetectPoseLayout(const std::string& list_path) {
  if (!EndsWith(list_path, ".csv")) return PoseLayout::kPairsText;
  std::ifstream in(list_path);
  if (!in) throw IoError("cannot open pair list '" + list_path + "'");
  std::string header, row;
  std::getline(in, header);
  const auto cols = util::SplitCsvLine(header);
  for (const auto& c : cols) {
    if (c == "frame_interval") return PoseLayout::kScanNet;
  }
  size_t calib = cols.size();
  for (size_t i = 0; i < cols.size(); ++i) {
    if (cols[i] == "calib1") calib = i;
  }
  if (calib == cols.size()) throw IoError(list_path + ":1: header lacks column 'calib1'");
  while (std::getline(in, row)) {
    if (row.find_first_not_of(" \t\r") == std::string::npos) continue;
    const auto cells = util::SplitCsvLine(row);
    if (calib >= cells.size()) break;
    if (EndsWith(cells[calib], ".h5")) return PoseLayout::kImcPt;
    if (EndsWith(cells[calib], ".npy") || EndsWith(cells[calib], ".npz"))
      return PoseLayout::kMegaDepth;
    break;
  }
  throw IoError("pair list '" + list_path +
                "': cannot tell its layout (calib1 is neither .h5 nor .npy); pass --layout");
}

std::vector<PosePair> LoadPosePairs(const std::string& list_path,
                                    const std::string& root,
                                    PoseLayout layout) {
  if (layout == PoseLayout::kAuto) layout = DetectPoseLayout(list_path);
  if (layout == PoseLayout::kPairsText) return LoadPairsText(list_path);
  const std::string base = root.empty() ? fs::path(list_path).parent_path().string() : root;
  return LoadCsv(list_path, base, layout);
}

void WritePosePairsText(const std::string& path, const std::vector<PosePair>& pairs) {
  std::ostringstream out;
  out.precision(17);
  for (const auto& p : pairs) {
    out << p.image0 << ' ' << p.image1 << ' ' << p.rot0 << ' ' << p.rot1;
    for (double v : p.K0.val) out << ' ' << v;
    for (double v : p.K1.val) out << ' ' << v;
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) out << ' ' << p.T_0to1.R(r, c);
      out << ' ' << p.T_0to1.t[r];
    }
    out << " 0 0 0 1\n";
  }
  io::WriteFileAtomic(path, out.str());
}

RelativePose RelativeFromExtrinsics(const cv::Matx33d& R0,
                                    const cv::Vec3d& t0,
                                    const cv::Matx33d& R1,
                                    const cv::Vec3d& t1) {
  RelativePose p;
  p.R = R1 * R0.t();
  p.t = t1 - p.R * t0;
  return p;
}

}  // namespace ness
