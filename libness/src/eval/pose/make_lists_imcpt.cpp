// SPDX-License-Identifier: MIT
// `ness make-lists imcpt` (docs/evaluation.md section 5.1). val: the pairs of
// set_100/new-vis-pairs/keys-th-0.1.npy (co-visibility 0.1 applied by the file). test: the pairs
// of dense/stereo/pairs-dilation-0.00-fixed2.h5 with vis1 > 0.1 and vis2 > 0.1 whose two images
// are in imw-2020-test/<scene>/, calibration written from the COLMAP model.
#include <hdf5.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <set>

#include "ness/error.hpp"

#include "libness/src/eval/pose/calibration_io.hpp"
#include "libness/src/eval/pose/colmap_model.hpp"
#include "libness/src/eval/pose/make_lists_internal.hpp"
#include "libness/src/io/hdf5_handle.hpp"
#include "libness/src/io/npy.hpp"
#include "libness/src/io/pickle.hpp"

namespace ness::pose_internal {
namespace {

namespace fs = std::filesystem;

void RequireFile(const fs::path& p, const std::string& why) {
  std::error_code ec;
  if (!fs::is_regular_file(p, ec)) throw IoError("missing '" + p.string() + "' (" + why + ")");
}

void AddValScene(const MakeListsOptions& o, const std::string& scene, PairList* list) {
  const std::string base = scene + "/set_100";
  const fs::path keys = fs::path(o.root) / base / "new-vis-pairs" / "keys-th-0.1.npy";
  std::ifstream probe(keys);
  if (!probe) throw IoError("cannot open IMC-PT pair file '" + keys.string() + "'");
  probe.close();
  std::ifstream in(keys, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  io::NpyContent c = io::ParseNpy(bytes, "'" + keys.string() + "'");
  std::vector<std::string> names;
  if (c.is_object) {
    for (const auto& v : c.objects) {
      if (v.kind != io::NpyValue::kString)
        throw IoError("'" + keys.string() + "': an element is not a string");
      names.push_back(v.text);
    }
  } else {
    if (c.array.strings.empty() && !c.array.data.empty())
      throw IoError("'" + keys.string() + "' holds numbers, not '<name1>-<name2>' strings");
    names = c.array.strings;
  }
  std::vector<std::pair<std::string, std::string>> pairs;
  for (size_t k = 0; k < names.size(); ++k) {
    const std::string& s = names[k];
    const size_t dash = s.find('-');
    if (dash == std::string::npos || dash == 0 || dash + 1 == s.size() ||
        s.find('-', dash + 1) != std::string::npos) {
      throw IoError("'" + keys.string() + "': element " + std::to_string(k) + " '" + s +
                    "' is not '<name1>-<name2>'");
    }
    pairs.emplace_back(s.substr(0, dash), s.substr(dash + 1));
  }
  std::sort(pairs.begin(), pairs.end());
  for (const auto& [a, b] : pairs) {
    const std::string ca = base + "/calibration/calibration_" + a + ".h5";
    const std::string cb = base + "/calibration/calibration_" + b + ".h5";
    RequireFile(fs::path(o.root) / ca, "calibration of a pair in " + keys.string());
    RequireFile(fs::path(o.root) / cb, "calibration of a pair in " + keys.string());
    list->rows.push_back({scene,
                          base + "/images/" + a + ".jpg",
                          base + "/images/" + b + ".jpg",
                          base + "/depth_maps/" + a + ".h5",
                          base + "/depth_maps/" + b + ".h5",
                          ca,
                          cb});
    ++list->pairs_per_scene[scene];
  }
}

// The pickled object of a deepdish / PyTables file: the bytes of the first row of the dataset
// "data" (or of the file's only dataset), stored as variable-length uint8 (an ObjectAtom VLArray).
std::string ReadPickledH5(const std::string& path) {
  const io::Hdf5ErrorsSilenced quiet;
  const io::Hdf5Handle file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
  if (!file.valid()) throw IoError("'" + path + "': cannot open HDF5 file");
  std::string name = "data";
  if (H5Lexists(file.get(), "data", H5P_DEFAULT) <= 0) {
    hsize_t n = 0;
    H5Gget_num_objs(file.get(), &n);
    name.clear();
    if (n == 1) {
      char buf[256] = {0};
      H5Gget_objname_by_idx(file.get(), 0, buf, sizeof(buf) - 1);
      name = buf;
    }
  }
  const io::Hdf5Handle ds(name.empty() ? -1 : H5Dopen2(file.get(), name.c_str(), H5P_DEFAULT));
  if (!ds.valid()) {
    throw IoError(
        "'" + path +
        "': no dataset 'data' (a deepdish-pickled pair dict) and not exactly one dataset");
  }
  const io::Hdf5Handle type(H5Dget_type(ds.get()));
  const io::Hdf5Handle space(H5Dget_space(ds.get()));
  const hssize_t rows = H5Sget_simple_extent_npoints(space.get());
  if (H5Tget_class(type.get()) != H5T_VLEN || rows < 1) {
    throw IoError("'" + path + "': dataset '" + name +
                  "' is not a variable-length byte array (pickled object)");
  }
  std::vector<hvl_t> vl(rows);
  const io::Hdf5Handle mem(H5Tvlen_create(H5T_NATIVE_UCHAR));
  if (H5Dread(ds.get(), mem.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, vl.data()) < 0) {
    throw IoError("'" + path + "': cannot read dataset '" + name + "'");
  }
  std::string out(static_cast<const char*>(vl[0].p), vl[0].len);
  H5Dvlen_reclaim(mem.get(), space.get(), H5P_DEFAULT, vl.data());
  return out;
}

void AddTestScene(const MakeListsOptions& o, const std::string& scene, PairList* list) {
  const fs::path dense = fs::path(o.root) / scene / "dense";
  const std::string images_bin = (dense / "sparse" / "images.bin").string();
  const std::string cameras_bin = (dense / "sparse" / "cameras.bin").string();
  const std::string pair_file = (dense / "stereo" / "pairs-dilation-0.00-fixed2.h5").string();
  const fs::path test_dir = fs::path(o.root) / "imw-2020-test" / scene;
  const auto images = ReadColmapImages(images_bin);
  const auto cameras = ReadColmapCameras(cameras_bin);
  const auto entries = io::ParsePickledPairDict(ReadPickledH5(pair_file), "'" + pair_file + "'");
  std::set<std::string> test_names;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(test_dir, ec)) {
    test_names.insert(e.path().filename().string());
  }
  if (ec) {
    throw IoError("cannot list the IMW2020 test images of " + scene + " in '" + test_dir.string() +
                  "': " + ec.message());
  }
  std::vector<std::pair<const ColmapImage*, const ColmapImage*>> kept;
  for (const auto& e : entries) {
    if (e.values.size() < 4) {
      throw IoError("'" + pair_file + "': pair (" + std::to_string(e.first) + ", " +
                    std::to_string(e.second) + ") has fewer than 4 values");
    }
    if (!(e.values[2] > o.min_visibility && e.values[3] > o.min_visibility)) continue;
    const auto a = images.find(static_cast<uint32_t>(e.first));
    const auto b = images.find(static_cast<uint32_t>(e.second));
    if (a == images.end() || b == images.end()) {
      throw IoError("'" + pair_file + "': pair (" + std::to_string(e.first) + ", " +
                    std::to_string(e.second) + ") names an image id not in '" + images_bin + "'");
    }
    if (!test_names.count(a->second.name) || !test_names.count(b->second.name)) continue;
    kept.emplace_back(&a->second, &b->second);
  }
  std::sort(kept.begin(), kept.end(), [](const auto& x, const auto& y) {
    return std::make_pair(x.first->name, x.second->name) <
           std::make_pair(y.first->name, y.second->name);
  });
  std::map<uint32_t, std::string> calib;
  auto calibration = [&](const ColmapImage& im) {
    auto it = calib.find(im.id);
    if (it != calib.end()) return it->second;
    const auto cam = cameras.find(im.camera_id);
    if (cam == cameras.end()) {
      throw IoError("'" + images_bin + "': image " + im.name + " uses camera " +
                    std::to_string(im.camera_id) + ", not in '" + cameras_bin + "'");
    }
    const std::string rel = scene + "/dense/calibration/" + Stem(im.name) + ".h5";
    WriteImcPtCalibration((fs::path(o.root) / rel).string(),
                          ColmapCalibration(im, cam->second, "'" + cameras_bin + "'"));
    ++list->calibration_files_written;
    return calib[im.id] = rel;
  };
  for (const auto& [a, b] : kept) {
    list->rows.push_back(
        {scene,
         scene + "/dense/images/" + a->name,
         scene + "/dense/images/" + b->name,
         scene + "/dense/stereo/depth_maps_clean_300_th_0.10/" + Stem(a->name) + ".h5",
         scene + "/dense/stereo/depth_maps_clean_300_th_0.10/" + Stem(b->name) + ".h5",
         calibration(*a),
         calibration(*b)});
    ++list->pairs_per_scene[scene];
  }
}

}  // namespace

void AddImcPtScene(const MakeListsOptions& o, const std::string& scene, PairList* list) {
  if (o.split == "val") {
    AddValScene(o, scene, list);
  } else {
    AddTestScene(o, scene, list);
  }
}

}  // namespace ness::pose_internal
