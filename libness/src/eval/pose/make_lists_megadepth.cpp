// SPDX-License-Identifier: MIT
// `ness make-lists megadepth` (docs/evaluation.md section 6): candidate pairs from the D2-Net
// scene_info overlap_matrix in [0.5, 1], 200 drawn per scene with the fixed seed, and the
// calibration files Undistorted_SfM/<scene>/data/<stem>.npz written from the scene_info intrinsics
// / poses.
#include <algorithm>
#include <filesystem>
#include <optional>

#include "ness/error.hpp"

#include "libness/src/eval/pose/calibration_io.hpp"
#include "libness/src/eval/pose/list_sampling.hpp"
#include "libness/src/eval/pose/make_lists_internal.hpp"
#include "libness/src/io/npy.hpp"
#include "libness/src/io/npz.hpp"

namespace ness::pose_internal {
namespace {

namespace fs = std::filesystem;

struct SceneInfo {
  std::vector<std::optional<std::string>> image_paths, depth_paths;
  std::vector<std::optional<std::vector<double>>> intrinsics, poses;  // 9 / 16 values
  std::vector<double> overlap;                                        // n x n
  size_t n = 0;
};

io::NpyContent Entry(const std::map<std::string, std::string>& entries,
                     const std::string& file,
                     const std::string& name) {
  const auto it = entries.find(name);
  if (it == entries.end()) throw IoError("'" + file + "': scene_info lacks '" + name + "'");
  return io::ParseNpy(it->second, "'" + file + "' entry '" + name + "'");
}

// A per-image string array: '<U' strings or an object array of str / None.
std::vector<std::optional<std::string>> Strings(const io::NpyContent& c, const std::string& what) {
  std::vector<std::optional<std::string>> out;
  if (!c.is_object) {
    if (c.array.strings.empty() && !c.array.data.empty())
      throw IoError(what + " holds numbers, not paths");
    for (const auto& s : c.array.strings) out.emplace_back(s);
    return out;
  }
  for (const io::NpyValue& v : c.objects) {
    if (v.kind == io::NpyValue::kString) {
      out.emplace_back(v.text);
    } else if (v.kind == io::NpyValue::kNone) {
      out.emplace_back(std::nullopt);
    } else {
      throw IoError(what + " holds an element that is neither a path nor None");
    }
  }
  return out;
}

// Per-image matrices of `size` values: a numeric (n, r, c) array or an object array of arrays /
// None.
std::vector<std::optional<std::vector<double>>> Matrices(const io::NpyContent& c,
                                                         size_t size,
                                                         const std::string& what) {
  std::vector<std::optional<std::vector<double>>> out;
  if (!c.is_object) {
    if (c.array.shape.empty() || c.array.data.size() != c.array.shape[0] * size)
      throw IoError(what + " is not an array of " + std::to_string(size) + "-element matrices");
    for (int i = 0; i < c.array.shape[0]; ++i) {
      out.emplace_back(std::vector<double>(c.array.data.begin() + i * size,
                                           c.array.data.begin() + (i + 1) * size));
    }
    return out;
  }
  for (const io::NpyValue& v : c.objects) {
    if (v.kind == io::NpyValue::kNone) {
      out.emplace_back(std::nullopt);
    } else if (v.kind == io::NpyValue::kArray && v.array.data.size() == size) {
      out.emplace_back(v.array.data);
    } else {
      throw IoError(what + " holds an element that is neither a " + std::to_string(size) +
                    "-element matrix nor None");
    }
  }
  return out;
}

SceneInfo ReadSceneInfo(const std::string& file) {
  const auto entries = io::ReadNpzEntries(file);
  SceneInfo s;
  const std::string w = "'" + file + "': ";
  s.image_paths = Strings(Entry(entries, file, "image_paths"), w + "'image_paths'");
  s.depth_paths = Strings(Entry(entries, file, "depth_paths"), w + "'depth_paths'");
  s.intrinsics = Matrices(Entry(entries, file, "intrinsics"), 9, w + "'intrinsics'");
  s.poses = Matrices(Entry(entries, file, "poses"), 16, w + "'poses'");
  const io::NpyContent ov = Entry(entries, file, "overlap_matrix");
  s.n = s.image_paths.size();
  if (ov.is_object || ov.array.shape.size() != 2 || ov.array.shape[0] != static_cast<int>(s.n) ||
      ov.array.shape[1] != static_cast<int>(s.n)) {
    throw IoError(w + "'overlap_matrix' is not a numeric " + std::to_string(s.n) + " x " +
                  std::to_string(s.n) + " array (one row per image path)");
  }
  s.overlap = ov.array.data;
  if (s.depth_paths.size() != s.n || s.intrinsics.size() != s.n || s.poses.size() != s.n) {
    throw IoError(w + "image_paths, depth_paths, intrinsics and poses differ in length");
  }
  return s;
}

std::string FindSceneInfo(const std::string& root, const std::string& scene) {
  for (const char* dir : {"scene_info", "SceneInfo"}) {
    const fs::path p = fs::path(root) / dir / (scene + ".npz");
    std::error_code ec;
    if (fs::exists(p, ec)) return p.string();
  }
  throw IoError("MegaDepth scene " + scene + ": no '" +
                (fs::path(root) / "scene_info" / (scene + ".npz")).string() + "'");
}

}  // namespace

void AddMegaDepthScene(const MakeListsOptions& o, const std::string& scene, PairList* list) {
  const std::string file = FindSceneInfo(o.root, scene);
  const SceneInfo s = ReadSceneInfo(file);
  auto usable = [&](size_t i) {
    return s.image_paths[i] && s.depth_paths[i] && s.intrinsics[i] && s.poses[i];
  };
  std::vector<std::pair<size_t, size_t>> candidates;  // np.where order (row-major)
  for (size_t i = 0; i < s.n; ++i) {
    for (size_t j = 0; j < s.n; ++j) {
      const double v = s.overlap[i * s.n + j];
      if (i != j && v >= o.min_overlap && v <= o.max_overlap && usable(i) && usable(j))
        candidates.emplace_back(i, j);
    }
  }
  ListRng rng(o.seed, "megadepth/" + scene);
  const size_t samples = o.samples > 0 ? o.samples : 200;
  std::vector<std::pair<size_t, size_t>> chosen;
  for (size_t k : SampleWithoutReplacement(candidates.size(), samples, &rng))
    chosen.push_back(candidates[k]);
  std::sort(chosen.begin(), chosen.end());
  std::map<size_t, std::string> calib;  // image index -> calibration path (written once)
  auto calibration = [&](size_t i) {
    auto it = calib.find(i);
    if (it != calib.end()) return it->second;
    const fs::path image(*s.image_paths[i]);
    const std::string rel = "Undistorted_SfM/" + scene + "/data/" + image.stem().string() + ".npz";
    Calibration c;
    const auto& K = *s.intrinsics[i];
    const auto& P = *s.poses[i];
    for (int r = 0; r < 3; ++r) {
      for (int k = 0; k < 3; ++k) {
        c.K(r, k) = K[3 * r + k];
        c.R(r, k) = P[4 * r + k];
      }
      c.t[r] = P[4 * r + 3];
    }
    WriteMegaDepthCalibration((fs::path(o.root) / rel).string(), c);
    ++list->calibration_files_written;
    return calib[i] = rel;
  };
  for (const auto& [i, j] : chosen) {
    list->rows.push_back({scene,
                          *s.image_paths[i],
                          *s.image_paths[j],
                          *s.depth_paths[i],
                          *s.depth_paths[j],
                          calibration(i),
                          calibration(j)});
    ++list->pairs_per_scene[scene];
  }
}

}  // namespace ness::pose_internal
