// SPDX-License-Identifier: MIT
// Hdf5FeatureReader (hdf5_feature_reader.hpp) on the HDF5 C API.
#include "libness/src/io/hdf5_feature_reader.hpp"

#include <vector>

#include "ness/error.hpp"

#include "libness/src/io/contained_read.hpp"
#include "libness/src/io/hdf5_util.hpp"

namespace ness::io {

namespace {

// The dimensions of the dataset "<image>/<name>" of `file`; empty when it is absent. Throws
// IoError for a dataset that is not numeric.
std::vector<hsize_t> Dims(hid_t file,
                          const std::string& path,
                          const std::string& image,
                          const std::string& name,
                          Hdf5Handle* set_out) {
  const std::string link = image + "/" + name;
  if (H5Lexists(file, link.c_str(), H5P_DEFAULT) <= 0) return {};
  Hdf5Handle set(H5Dopen2(file, link.c_str(), H5P_DEFAULT));
  if (!set.valid()) {
    throw IoError(path + ": cannot open '" + link + "': " + Hdf5Reason());
  }
  const Hdf5Handle type(H5Dget_type(set.get()));
  const H5T_class_t cls = H5Tget_class(type.get());
  if (cls != H5T_FLOAT && cls != H5T_INTEGER) {
    throw IoError(path + ": '" + link + "' is not a numeric dataset");
  }
  const Hdf5Handle space(H5Dget_space(set.get()));
  const int rank = H5Sget_simple_extent_ndims(space.get());
  if (rank < 0) throw IoError(path + ": cannot read the shape of '" + link + "'");
  std::vector<hsize_t> dims(rank);
  if (rank > 0) H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr);
  if (dims.empty()) dims.push_back(1);  // a scalar: refused by the shape checks
  if (set_out) *set_out = std::move(set);
  return dims;
}

std::string Shape(const std::vector<hsize_t>& dims) {
  std::string s;
  for (size_t i = 0; i < dims.size(); ++i) s += (i ? " x " : "") + std::to_string(dims[i]);
  return s;
}

void ReadAll(const Hdf5Handle& set, const std::string& what, cv::Mat* out) {
  if (out->total() == 0) return;
  if (H5Dread(set.get(), H5T_NATIVE_FLOAT, H5S_ALL, H5S_ALL, H5P_DEFAULT, out->ptr<float>()) < 0) {
    throw IoError(what + ": " + Hdf5Reason());
  }
}

}  // namespace

Hdf5FeatureReader::Hdf5FeatureReader(const std::string& path) : path_(path) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  if (H5Fis_hdf5(path.c_str()) <= 0) {
    throw IoError(path + ": cannot read the features file (missing, or not an HDF5 file)");
  }
  // The listing and the lookups of every image's datasets first run in a child process: a
  // damaged file can crash libhdf5 (docs/reliability.md, Fuzzing).
  CheckReadInChild(path, "the features file", [&] {
    const Hdf5Handle file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
    if (!file.valid()) return;
    for (const auto& image : Hdf5ImageGroups(file.get(), path)) {
      for (const char* name : {"keypoints", "descriptors"}) {
        try {
          Dims(file.get(), path, image, name, nullptr);
        } catch (const IoError&) {
          // reported by the in-process read
        }
      }
    }
  });
  file_ = Hdf5Handle(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
  if (!file_.valid()) throw IoError(path + ": cannot open the features file: " + Hdf5Reason());
  images_ = Hdf5ImageGroups(file_.get(), path);
}

void Hdf5FeatureReader::DescriptorShape(const std::string& name,
                                        long long* num_keypoints,
                                        long long* dim) const {
  const auto kp = Dims(file_.get(), path_, name, "keypoints", nullptr);
  if (kp.size() != 2 || kp[1] != 2) {
    throw IoError(path_ + ": image '" + name + "': keypoints must be N x 2, found " + Shape(kp));
  }
  const auto desc = Dims(file_.get(), path_, name, "descriptors", nullptr);
  if (desc.empty()) {
    throw IoError(path_ + ": image '" + name +
                  "' has no descriptors (extract with --descriptor sift or rootsift)");
  }
  if (desc.size() != 2 || desc[1] != kp[0]) {
    throw IoError(path_ + ": image '" + name + "': descriptors must be D x N with N = " +
                  std::to_string(kp[0]) + " keypoints, found " + Shape(desc));
  }
  if (kp[0] > static_cast<hsize_t>(1) << 30 || desc[0] == 0 || desc[0] > (1u << 16)) {
    throw IoError(path_ + ": image '" + name + "': unusable descriptor shape " + Shape(desc));
  }
  *num_keypoints = static_cast<long long>(kp[0]);
  *dim = static_cast<long long>(desc[0]);
}

StoredFeatures Hdf5FeatureReader::Read(const std::string& name) const {
  long long n = 0, d = 0;
  DescriptorShape(name, &n, &d);
  Hdf5Handle kp_set, desc_set;
  Dims(file_.get(), path_, name, "keypoints", &kp_set);
  Dims(file_.get(), path_, name, "descriptors", &desc_set);
  StoredFeatures f;
  f.keypoints.create(static_cast<int>(n), 2, CV_32F);
  ReadAll(kp_set, path_ + ": cannot read the keypoints of '" + name + "'", &f.keypoints);
  cv::Mat dn(static_cast<int>(d), static_cast<int>(n), CV_32F);
  ReadAll(desc_set, path_ + ": cannot read the descriptors of '" + name + "'", &dn);
  f.descriptors = dn.t();
  return f;
}

}  // namespace ness::io
