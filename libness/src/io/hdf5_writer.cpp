// SPDX-License-Identifier: MIT
// The hloc-layout HDF5 writer on the HDF5 C API. The whole file is built as "<output>.tmp.*"
// (a copy of the existing file when resuming) and renamed over <output> by Commit().
#include <hdf5.h>

#include <cstdio>
#include <filesystem>
#include <set>
#include <system_error>
#include <utility>
#include <vector>

#include "ness/error.hpp"

#include "libness/src/io/atomic_file.hpp"
#include "libness/src/io/feature_arrays.hpp"
#include "libness/src/io/writers.hpp"

namespace ness::io {

namespace {

namespace fs = std::filesystem;

hid_t TypeOf(const std::string& descr) {
  if (descr == "<f4") return H5T_IEEE_F32LE;
  if (descr == "<i8") return H5T_STD_I64LE;
  if (descr == "|u1") return H5T_STD_U8LE;
  throw InvalidArgument("hdf5 writer: unsupported dtype " + descr);
}

hid_t NativeTypeOf(const std::string& descr) {
  if (descr == "<f4") return H5T_NATIVE_FLOAT;
  if (descr == "<i8") return H5T_NATIVE_INT64;
  return H5T_NATIVE_UINT8;
}

// Collects "a/b.jpg" for every group holding a `keypoints` dataset.
herr_t CollectImageGroup(hid_t, const char* name, const H5O_info_t* info, void* data) {
  if (info->type != H5O_TYPE_DATASET) return 0;
  const std::string path = name;
  const std::string leaf = "keypoints";
  if (path == leaf) return 0;  // a dataset at the root is no image group
  if (path.size() > leaf.size() + 1 &&
      path.compare(path.size() - leaf.size(), leaf.size(), leaf) == 0 &&
      path[path.size() - leaf.size() - 1] == '/') {
    static_cast<std::set<std::string>*>(data)->insert(
        path.substr(0, path.size() - leaf.size() - 1));
  }
  return 0;
}

std::string ReadStringAttribute(hid_t object, const std::string& name) {
  if (H5Aexists(object, name.c_str()) <= 0) return "";
  const hid_t attr = H5Aopen(object, name.c_str(), H5P_DEFAULT);
  const hid_t type = H5Aget_type(attr);
  std::string value;
  if (H5Tget_class(type) == H5T_STRING && !H5Tis_variable_str(type)) {
    value.resize(H5Tget_size(type));
    const hid_t mem = H5Tcopy(H5T_C_S1);
    H5Tset_size(mem, value.size());
    H5Tset_strpad(mem, H5T_STR_NULLPAD);
    if (H5Aread(attr, mem, value.data()) < 0) value.clear();
    H5Tclose(mem);
    value.resize(value.find('\0') == std::string::npos ? value.size() : value.find('\0'));
  }
  H5Tclose(type);
  H5Aclose(attr);
  return value;
}

void WriteStringAttribute(hid_t object, const std::string& name, const std::string& value) {
  if (H5Aexists(object, name.c_str()) > 0) H5Adelete(object, name.c_str());
  const hid_t type = H5Tcopy(H5T_C_S1);
  H5Tset_size(type, std::max<size_t>(1, value.size()));
  H5Tset_strpad(type, H5T_STR_NULLPAD);
  const hid_t space = H5Screate(H5S_SCALAR);
  const hid_t attr = H5Acreate2(object, name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT);
  const herr_t status = attr < 0 ? -1 : H5Awrite(attr, type, value.c_str());
  if (attr >= 0) H5Aclose(attr);
  H5Sclose(space);
  H5Tclose(type);
  if (status < 0) throw IoError("hdf5: cannot write attribute " + name);
}

class Hdf5Writer : public FeatureWriter {
 public:
  explicit Hdf5Writer(const FeatureWriterOptions& options) : options_(options) {
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // errors become exceptions, not stderr dumps
    std::error_code dir_ec;
    if (fs::is_directory(options_.output, dir_ec)) {
      throw IoError(options_.output +
                    ": is a directory; --output names the HDF5 file to write (or use --format "
                    "colmap / npz, which write into a directory)");
    }
    CreateParentDirectories(options_.output);
    tmp_ = TempPathFor(options_.output);
    std::error_code ec;
    const bool exists = fs::exists(options_.output, ec);
    if (options_.resume && exists) {
      if (H5Fis_hdf5(options_.output.c_str()) <= 0) {
        throw IoError(options_.output + ": --resume: not an HDF5 file");
      }
      fs::copy_file(options_.output, tmp_, fs::copy_options::overwrite_existing, ec);
      if (ec) throw IoError(options_.output + ": cannot copy for resuming: " + ec.message());
      file_ = H5Fopen(tmp_.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
      if (file_ < 0) {
        std::remove(tmp_.c_str());
        throw IoError(options_.output + ": cannot open HDF5 file for resuming");
      }
      H5Ovisit(file_, H5_INDEX_NAME, H5_ITER_NATIVE, CollectImageGroup, &names_);
      for (const auto& [key, value] : options_.attributes) {
        const std::string old = ReadStringAttribute(file_, key);
        if (!old.empty() && old != value) {
          H5Fclose(file_);
          file_ = -1;
          std::remove(tmp_.c_str());
          throw InvalidArgument(options_.output + " was written with " + key + " = " + old +
                                ", this run has " + key + " = " + value +
                                "; resume only with the same settings (or choose another output)");
        }
      }
    } else {
      file_ = H5Fcreate(tmp_.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
      if (file_ < 0) throw IoError(options_.output + ": cannot create HDF5 file " + tmp_);
    }
  }

  ~Hdf5Writer() override {
    if (file_ >= 0) {
      H5Fclose(file_);
      std::remove(tmp_.c_str());
    }
  }

  bool Contains(const std::string& name) const override { return names_.count(name) > 0; }

  std::string PathFor(const std::string&) const override { return options_.output; }

  std::vector<PlannedFile> PlannedFiles(const std::vector<std::string>&) const override {
    return {{options_.output, "", "the output"}};
  }

  std::vector<std::pair<std::string, std::string>> NameConflicts(
      const std::vector<std::string>& names) const override {
    std::set<std::string> fresh(names.begin(), names.end());
    std::vector<std::pair<std::string, std::string>> conflicts;
    auto scan = [&](const std::string& name, bool existing) {
      for (size_t slash = name.find('/'); slash != std::string::npos;
           slash = name.find('/', slash + 1)) {
        const std::string prefix = name.substr(0, slash);
        // Pairs of images already in the file cannot conflict (the file holds both).
        if (fresh.count(prefix) || (!existing && names_.count(prefix))) {
          conflicts.emplace_back(name, prefix);
          return;
        }
      }
    };
    for (const auto& name : names) scan(name, false);
    for (const auto& name : names_) scan(name, true);
    return conflicts;
  }

  void Write(const ImageFeatures& features) override {
    if (file_ < 0) throw InvalidArgument(options_.output + ": Write after Commit");
    CheckImageName(features.name);
    const auto arrays = FeatureArrays(features);
    const std::string& name = features.name;
    // A '/' nests groups: never put an image inside another's group, never delete a group
    // that holds other images (CheckExtractionOutputs refuses such names before any work).
    for (size_t slash = name.find('/'); slash != std::string::npos;
         slash = name.find('/', slash + 1)) {
      if (names_.count(name.substr(0, slash))) {
        throw IoError(options_.output + ": image '" + name + "' would be a group inside image '" +
                      name.substr(0, slash) + "'");
      }
    }
    const auto nested = names_.lower_bound(name + "/");
    if (nested != names_.end() && nested->compare(0, name.size() + 1, name + "/") == 0) {
      throw IoError(options_.output + ": writing image '" + name + "' would delete image '" +
                    *nested + "' (a group inside it)");
    }
    if (H5Lexists(file_, name.c_str(), H5P_DEFAULT) > 0)
      H5Ldelete(file_, name.c_str(), H5P_DEFAULT);
    const hid_t lcpl = H5Pcreate(H5P_LINK_CREATE);
    H5Pset_create_intermediate_group(lcpl, 1);
    const hid_t group = H5Gcreate2(file_, name.c_str(), lcpl, H5P_DEFAULT, H5P_DEFAULT);
    H5Pclose(lcpl);
    if (group < 0) {
      throw IoError(options_.output + ": cannot create group '" + name +
                    "' (does a dataset or image of that name exist?)");
    }
    bool ok = true;
    for (const auto& a : arrays) {
      std::vector<hsize_t> dims(a.shape.begin(), a.shape.end());
      const hid_t space = H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr);
      const hid_t set = H5Dcreate2(
          group, a.name.c_str(), TypeOf(a.descr), space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
      if (set < 0 ||
          (!a.data.empty() &&
           H5Dwrite(set, NativeTypeOf(a.descr), H5S_ALL, H5S_ALL, H5P_DEFAULT, a.data.data()) <
               0)) {
        ok = false;
      }
      if (set >= 0) H5Dclose(set);
      H5Sclose(space);
      if (!ok) break;
    }
    H5Gclose(group);
    if (!ok) {
      H5Ldelete(file_, name.c_str(), H5P_DEFAULT);
      throw IoError(options_.output + ": cannot write datasets of '" + name + "'");
    }
    names_.insert(name);
  }

  void Commit() override {
    if (file_ < 0) return;
    for (const auto& [key, value] : options_.attributes) WriteStringAttribute(file_, key, value);
    WriteStringAttribute(file_,
                         "keypoint_convention",
                         "hloc: pixel centres at integer coordinates (x, y); COLMAP = +0.5");
    const herr_t flushed = H5Fflush(file_, H5F_SCOPE_GLOBAL);
    const herr_t closed = H5Fclose(file_);
    file_ = -1;
    if (flushed < 0 || closed < 0) {
      std::remove(tmp_.c_str());
      throw IoError(options_.output + ": cannot finish HDF5 file");
    }
    RenameFile(tmp_, options_.output);
  }

 private:
  FeatureWriterOptions options_;
  std::string tmp_;
  hid_t file_ = -1;
  std::set<std::string> names_;
};

}  // namespace

std::unique_ptr<FeatureWriter> CreateHdf5Writer(const FeatureWriterOptions& options) {
  return std::make_unique<Hdf5Writer>(options);
}

}  // namespace ness::io
