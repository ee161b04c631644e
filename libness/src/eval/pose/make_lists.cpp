// SPDX-License-Identifier: MIT
// `ness make-lists` (make_lists.hpp): options, default scenes, dispatch per scene, CSV output.
#include "ness/eval/make_lists.hpp"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "ness/error.hpp"

#include "base/io/atomic_file.hpp"
#include "base/util/check_options.hpp"
#include "libness/src/eval/pose/make_lists_internal.hpp"

namespace ness {
namespace {

namespace fs = std::filesystem;

const char* const kImcPtVal[] = {"reichstag", "sacre_coeur", "st_peters_square"};
const char* const kImcPtTest[] = {"british_museum",
                                  "florence_cathedral_side",
                                  "lincoln_memorial_statue",
                                  "milan_cathedral",
                                  "mount_rushmore",
                                  "piazza_san_marco",
                                  "sagrada_familia",
                                  "st_pauls_cathedral"};
const char* const kMegaDepthTest[] = {
    "0000", "0002", "0003", "0011", "0016", "0020", "0022", "0025", "0026", "0033", "0047", "0050",
    "0094", "0103", "0105", "0107", "0121", "0129", "0143", "0168", "0175", "0176", "0177", "0178",
    "0204", "0223", "0229", "0265", "0294", "0349", "0366", "0412", "0430", "0443", "0474", "0768",
    "0860", "1001", "4541", "5013", "5014", "5015", "5016", "5017", "5018"};

bool Fail(std::string* error, const std::string& what) {
  if (error) *error = "Invalid MakeListsOptions::" + what;
  return false;
}

}  // namespace

bool MakeListsOptions::Check(std::string* error) const {
  if (dataset != "imcpt" && dataset != "megadepth" && dataset != "scannet")
    return Fail(error, "dataset '" + dataset + "' (valid: imcpt, megadepth, scannet)");
  if (root.empty()) return Fail(error, "root: must not be empty");
  if (split != "test" && split != "val") return Fail(error, "split '" + split + "' (test, val)");
  if (dataset == "megadepth" && split != "test")
    return Fail(error, "split: MegaDepth has only a test split");
  if (samples < -1 || samples == 0) return Fail(error, "samples: must be >= 1 (or -1 = default)");
  if (!(min_visibility >= 0 && min_visibility <= 1))
    return Fail(error, "min_visibility: must be in [0, 1]");
  if (!(min_overlap <= max_overlap)) return Fail(error, "min_overlap: must be <= max_overlap");
  if (intervals.empty()) return Fail(error, "intervals: must not be empty");
  for (int d : intervals) {
    if (d < 1) return Fail(error, "intervals: every interval must be >= 1");
  }
  return true;
}

std::vector<std::string> DefaultListScenes(const MakeListsOptions& o) {
  std::vector<std::string> out;
  if (o.dataset == "imcpt") {
    if (o.split == "val") {
      out.assign(std::begin(kImcPtVal), std::end(kImcPtVal));
    } else {
      out.assign(std::begin(kImcPtTest), std::end(kImcPtTest));
    }
  } else if (o.dataset == "megadepth") {
    out.assign(std::begin(kMegaDepthTest), std::end(kMegaDepthTest));
  } else {
    const fs::path list = fs::path(o.root) / ("scannetv2_" + o.split + ".txt");
    std::ifstream in(list);
    if (in) {
      std::string line;
      while (std::getline(in, line)) {
        line.erase(std::remove_if(line.begin(), line.end(), ::isspace), line.end());
        if (!line.empty()) out.push_back(line);
      }
      if (out.empty()) throw IoError("'" + list.string() + "' lists no scenes");
    } else {
      const fs::path scans = fs::path(o.root) / (o.split == "test" ? "scans_test" : "scans");
      std::error_code ec;
      for (const auto& e : fs::directory_iterator(scans, ec)) {
        if (e.is_directory()) out.push_back(e.path().filename().string());
      }
      if (ec)
        throw IoError("cannot list ScanNet scenes in '" + scans.string() + "': " + ec.message());
      std::sort(out.begin(), out.end());
      if (out.empty()) throw IoError("no ScanNet scenes in '" + scans.string() + "'");
    }
  }
  return out;
}

PairList MakePairList(const MakeListsOptions& options) {
  util::ThrowIfInvalid(options);
  PairList list;
  list.header = {"", "scene_name", "image1", "image2", "depth1", "depth2", "calib1", "calib2"};
  if (options.dataset == "scannet") list.header.insert(list.header.begin() + 2, "frame_interval");
  const std::vector<std::string> scenes =
      options.scenes.empty() ? DefaultListScenes(options) : options.scenes;
  for (const std::string& scene : scenes) {
    list.pairs_per_scene[scene] = 0;
    if (options.dataset == "imcpt") {
      pose_internal::AddImcPtScene(options, scene, &list);
    } else if (options.dataset == "megadepth") {
      pose_internal::AddMegaDepthScene(options, scene, &list);
    } else {
      pose_internal::AddScanNetScene(options, scene, &list);
    }
  }
  return list;
}

void WritePairListCsv(const std::string& path, const PairList& list) {
  std::ostringstream s;
  for (size_t c = 0; c < list.header.size(); ++c) s << (c ? "," : "") << list.header[c];
  s << "\n";
  for (size_t r = 0; r < list.rows.size(); ++r) {
    s << r;
    for (const std::string& cell : list.rows[r]) {
      if (cell.find_first_of(",\"\n") != std::string::npos) {
        throw InvalidArgument("pair list cell '" + cell + "' holds a comma, quote or newline");
      }
      s << "," << cell;
    }
    s << "\n";
  }
  io::CreateParentDirectories(path);
  io::WriteFileAtomic(path, s.str());
}

namespace pose_internal {

std::string Stem(const std::string& path) { return fs::path(path).stem().string(); }

}  // namespace pose_internal
}  // namespace ness
