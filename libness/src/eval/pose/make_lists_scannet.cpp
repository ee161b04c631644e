// SPDX-License-Identifier: MIT
// `ness make-lists scannet` (docs/evaluation.md section 7.1): per scene and frame interval d (10,
// 30, 60 in this order), first frames drawn without replacement from frames[:-d] minus the ones
// drawn for earlier intervals; second frame n + d; pairs with a missing or non-finite pose dropped.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <set>

#include "ness/error.hpp"

#include "libness/src/eval/pose/calibration_io.hpp"
#include "libness/src/eval/pose/list_sampling.hpp"
#include "libness/src/eval/pose/make_lists_internal.hpp"

namespace ness::pose_internal {
namespace {

namespace fs = std::filesystem;

// Frame ids of <scene>/pose/<n>.txt, sorted.
std::vector<long> PoseFrames(const fs::path& pose_dir) {
  std::error_code ec;
  if (!fs::is_directory(pose_dir, ec))
    throw IoError("ScanNet scene lacks its pose folder '" + pose_dir.string() + "'");
  std::vector<long> frames;
  for (const auto& e : fs::directory_iterator(pose_dir, ec)) {
    const std::string name = e.path().filename().string();
    if (e.path().extension() != ".txt") continue;
    const std::string stem = e.path().stem().string();
    if (stem.empty() || stem.find_first_not_of("0123456789") != std::string::npos) {
      throw IoError("'" + e.path().string() + "': pose file name is not a frame number");
    }
    frames.push_back(std::stol(stem));
  }
  if (ec) throw IoError("cannot list '" + pose_dir.string() + "': " + ec.message());
  std::sort(frames.begin(), frames.end());
  return frames;
}

bool FinitePose(const fs::path& file) {
  for (double v : ReadMatrixText(file.string(), 4, 4)) {
    if (!std::isfinite(v)) return false;
  }
  return true;
}

}  // namespace

void AddScanNetScene(const MakeListsOptions& o, const std::string& scene, PairList* list) {
  const std::string scans = o.split == "test" ? "scans_test" : "scans";
  const std::string rel = scans + "/" + scene;
  const fs::path pose_dir = fs::path(o.root) / rel / "pose";
  const std::vector<long> frames = PoseFrames(pose_dir);
  const std::set<long> present(frames.begin(), frames.end());
  const size_t samples = o.samples > 0 ? o.samples : (o.split == "test" ? 74 : 9);
  std::set<long> used;
  for (int d : o.intervals) {
    std::vector<long> pool;
    const size_t end = frames.size() > static_cast<size_t>(d) ? frames.size() - d : 0;
    for (size_t i = 0; i < end; ++i) {
      if (!used.count(frames[i])) pool.push_back(frames[i]);
    }
    ListRng rng(o.seed, "scannet/" + o.split + "/" + scene + "/" + std::to_string(d));
    std::vector<long> firsts;
    for (size_t k : SampleWithoutReplacement(pool.size(), samples, &rng)) firsts.push_back(pool[k]);
    used.insert(firsts.begin(), firsts.end());
    std::sort(firsts.begin(), firsts.end());
    for (long a : firsts) {
      const long b = a + d;
      if (!present.count(b)) continue;  // the second frame was not exported
      const std::string pa = rel + "/pose/" + std::to_string(a) + ".txt";
      const std::string pb = rel + "/pose/" + std::to_string(b) + ".txt";
      if (!FinitePose(fs::path(o.root) / pa) || !FinitePose(fs::path(o.root) / pb)) continue;
      list->rows.push_back({scene,
                            std::to_string(d),
                            rel + "/color/" + std::to_string(a) + ".jpg",
                            rel + "/color/" + std::to_string(b) + ".jpg",
                            rel + "/depth/" + std::to_string(a) + ".png",
                            rel + "/depth/" + std::to_string(b) + ".png",
                            pa,
                            pb});
      ++list->pairs_per_scene[scene];
    }
  }
}

}  // namespace ness::pose_internal
