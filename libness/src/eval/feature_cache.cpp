// SPDX-License-Identifier: MIT
// HDF5 feature cache (feature_cache.hpp) on the HDF5 C API.
#include "feature_cache.hpp"

#include <hdf5.h>

#include <filesystem>
#include <sstream>
#include <vector>

#include "ness/error.hpp"

#include "libness/src/io/hdf5_handle.hpp"

namespace ness::eval {
namespace {

// HDF5 group names may not contain '/'; '.' alone is reserved.
std::string GroupName(const std::string& key) {
  std::string out = "img:";
  for (char c : key) out += c == '/' ? '|' : c;
  return out;
}

void WriteFloats(hid_t group, const char* name, const float* data, hsize_t rows, hsize_t cols) {
  hsize_t dims[2] = {rows, cols};
  const io::Hdf5Handle space(H5Screate_simple(2, dims, nullptr));
  const io::Hdf5Handle set(H5Dcreate2(
      group, name, H5T_NATIVE_FLOAT, space.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
  if (rows * cols > 0) H5Dwrite(set.get(), H5T_NATIVE_FLOAT, H5S_ALL, H5S_ALL, H5P_DEFAULT, data);
}

bool ReadFloats(
    hid_t group, const char* name, std::vector<float>* out, hsize_t* rows, hsize_t* cols) {
  const io::Hdf5Handle set(H5Dopen2(group, name, H5P_DEFAULT));
  if (!set.valid()) return false;
  const io::Hdf5Handle space(H5Dget_space(set.get()));
  hsize_t dims[2] = {0, 0};
  if (H5Sget_simple_extent_dims(space.get(), dims, nullptr) != 2) return false;
  out->resize(dims[0] * dims[1]);
  *rows = dims[0];
  *cols = dims[1];
  return out->empty() ||
         H5Dread(set.get(), H5T_NATIVE_FLOAT, H5S_ALL, H5S_ALL, H5P_DEFAULT, out->data()) >= 0;
}

void WriteIntAttr(hid_t obj, const char* name, int v) {
  const io::Hdf5Handle space(H5Screate(H5S_SCALAR));
  const io::Hdf5Handle attr(
      H5Acreate2(obj, name, H5T_NATIVE_INT, space.get(), H5P_DEFAULT, H5P_DEFAULT));
  H5Awrite(attr.get(), H5T_NATIVE_INT, &v);
}

int ReadIntAttr(hid_t obj, const char* name) {
  int v = 0;
  const io::Hdf5Handle attr(H5Aopen(obj, name, H5P_DEFAULT));
  if (!attr.valid()) return -1;
  H5Aread(attr.get(), H5T_NATIVE_INT, &v);
  return v;
}

std::string ReadSignature(hid_t file) {
  const io::Hdf5Handle attr(H5Aopen(file, "signature", H5P_DEFAULT));
  if (!attr.valid()) return "";
  const io::Hdf5Handle type(H5Aget_type(attr.get()));
  std::string s(H5Tget_size(type.get()), '\0');
  H5Aread(attr.get(), type.get(), s.data());
  while (!s.empty() && s.back() == '\0') s.pop_back();
  return s;
}

void WriteSignature(hid_t file, const std::string& sig) {
  const io::Hdf5Handle type(H5Tcopy(H5T_C_S1));
  H5Tset_size(type.get(), sig.size() + 1);
  const io::Hdf5Handle space(H5Screate(H5S_SCALAR));
  const io::Hdf5Handle attr(
      H5Acreate2(file, "signature", type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT));
  H5Awrite(attr.get(), type.get(), sig.c_str());
}

}  // namespace

std::string FeatureSignature(const FeatureOptions& f) {
  std::ostringstream s;
  s << "detector=" << f.detector << ";k=" << f.num_keypoints << ";descriptor=" << f.descriptor
    << ";patch=" << f.patch_size << ";model=" << f.model;
  if (f.score_threshold != 0.0f) s << ";score_threshold=" << f.score_threshold;
  const DetectorSettings settings = f.EffectiveSettings();
  s.precision(17);
  for (const auto& [name, value] : settings.numeric) s << ";" << name << "=" << value;
  for (const auto& [name, value] : settings.text) s << ";" << name << "=" << value;
  return s.str();
}

FeatureCache::FeatureCache(const std::string& path, const std::string& signature) : path_(path) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // errors are reported by return codes here
  std::error_code ec;
  io::Hdf5Handle file;
  if (std::filesystem::exists(path, ec)) {
    file = io::Hdf5Handle(H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT));
    if (!file.valid()) throw IoError(path + ": not a readable HDF5 feature cache");
    const std::string stored = ReadSignature(file.get());
    if (stored != signature) {
      throw IoError(path + ": feature cache of another method or parameters ('" + stored +
                    "', wanted '" + signature + "'); delete it or choose another --cache");
    }
  } else {
    if (std::filesystem::path(path).has_parent_path())
      std::filesystem::create_directories(std::filesystem::path(path).parent_path(), ec);
    file = io::Hdf5Handle(H5Fcreate(path.c_str(), H5F_ACC_EXCL, H5P_DEFAULT, H5P_DEFAULT));
    if (!file.valid()) throw IoError(path + ": cannot create HDF5 feature cache");
    WriteSignature(file.get(), signature);
  }
  file_ = file.release();
}

FeatureCache::~FeatureCache() { io::Hdf5Handle(static_cast<hid_t>(file_)).Close(); }

bool FeatureCache::Load(const std::string& key, Features* f) {
  const std::string name = GroupName(key);
  if (H5Lexists(file_, name.c_str(), H5P_DEFAULT) <= 0) return false;
  const io::Hdf5Handle group(H5Gopen2(file_, name.c_str(), H5P_DEFAULT));
  if (!group.valid()) return false;
  const hid_t g = group.get();
  std::vector<float> pts, sc, desc;
  hsize_t pr = 0, pc = 0, sr = 0, scols = 0, dr = 0, dc = 0;
  const bool ok = ReadFloats(g, "points", &pts, &pr, &pc) &&
                  ReadFloats(g, "scores", &sc, &sr, &scols) &&
                  ReadFloats(g, "descriptors", &desc, &dr, &dc) && pc == 2 && sr == pr && dr == pr;
  f->width = ReadIntAttr(g, "width");
  f->height = ReadIntAttr(g, "height");
  if (!ok || f->width < 0 || f->height < 0) return false;  // incomplete entry: recompute
  f->points.resize(pr);
  f->scores.assign(sc.begin(), sc.end());
  for (hsize_t i = 0; i < pr; ++i) f->points[i] = {pts[2 * i], pts[2 * i + 1]};
  f->descriptors = cv::Mat(static_cast<int>(dr), static_cast<int>(dc), CV_32F);
  if (!desc.empty()) std::copy(desc.begin(), desc.end(), f->descriptors.ptr<float>());
  return true;
}

void FeatureCache::Store(const std::string& key, const Features& f) {
  const std::string name = GroupName(key);
  if (H5Lexists(file_, name.c_str(), H5P_DEFAULT) > 0) H5Ldelete(file_, name.c_str(), H5P_DEFAULT);
  const io::Hdf5Handle group(
      H5Gcreate2(file_, name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
  if (!group.valid()) throw IoError(path_ + ": cannot write features of " + key);
  const hid_t g = group.get();
  std::vector<float> pts;
  for (const auto& p : f.points) {
    pts.push_back(p.x);
    pts.push_back(p.y);
  }
  cv::Mat d = f.descriptors.isContinuous() ? f.descriptors : f.descriptors.clone();
  WriteFloats(g, "points", pts.data(), f.points.size(), 2);
  WriteFloats(g, "scores", f.scores.data(), f.scores.size(), 1);
  WriteFloats(g, "descriptors", d.empty() ? nullptr : d.ptr<float>(), d.rows, d.cols);
  WriteIntAttr(g, "width", f.width);
  WriteIntAttr(g, "height", f.height);
  H5Fflush(file_, H5F_SCOPE_GLOBAL);
}

}  // namespace ness::eval
