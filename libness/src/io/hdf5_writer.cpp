// SPDX-License-Identifier: MIT
// The hloc-layout HDF5 writer on the HDF5 C API. Images are written into the output's working
// file (Hdf5WorkingFile: "<output>.tmp.*", a copy of the existing output when resuming, locked,
// checkpointed by a durable copy over <output>, committed by a rename), so that <output> is
// always a complete, readable file holding every image up to the last checkpoint.
#include <hdf5.h>

#include <filesystem>
#include <memory>
#include <set>
#include <system_error>
#include <utility>
#include <vector>

#include "ness/error.hpp"

#include "libness/src/io/feature_arrays.hpp"
#include "libness/src/io/hdf5_handle.hpp"
#include "libness/src/io/hdf5_util.hpp"
#include "libness/src/io/hdf5_working_file.hpp"
#include "libness/src/io/writers.hpp"

namespace ness::io {

namespace {

namespace fs = std::filesystem;

class Hdf5Writer : public FeatureWriter {
 public:
  explicit Hdf5Writer(const FeatureWriterOptions& options) : options_(options) {
    const std::string& out = options_.output;
    std::error_code ec;
    if (fs::is_directory(out, ec)) {
      throw IoError(out +
                    ": is a directory; --output names the HDF5 file to write (or use --format "
                    "colmap / npz, which write into a directory)");
    }
    file_ = std::make_unique<Hdf5WorkingFile>(
        out, options_.resume, [&](const std::string& path) { ReadForResume(path); });
    try {
      if (file_->resumed()) {
        names_ = Hdf5ImageGroups(file_->get(), out);
        file_->CheckSettings(options_.attributes);
      }
      WriteRootAttributes();
    } catch (...) {
      file_->Abandon();  // the working copy is removed; the output stays as it was
      throw;
    }
  }

  ~Hdf5Writer() override = default;  // the working file is abandoned without Commit()

  bool Contains(const std::string& name) const override { return names_.count(name) > 0; }

  std::string PathFor(const std::string&) const override { return options_.output; }

  std::vector<std::string> stale_files_removed() const override {
    return file_->stale_files_removed();
  }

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
    if (!file_->valid()) throw InvalidArgument(options_.output + ": Write after Commit");
    CheckImageName(features.name);
    const auto arrays = FeatureArrays(features, options_.as_half);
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
    if (H5Lexists(file_->get(), name.c_str(), H5P_DEFAULT) > 0)
      H5Ldelete(file_->get(), name.c_str(), H5P_DEFAULT);
    const std::string reason = WriteGroup(name, arrays);
    if (!reason.empty()) {
      H5Ldelete(file_->get(), name.c_str(), H5P_DEFAULT);
      throw IoError(options_.output + ": cannot write the datasets of '" + name + "': " + reason);
    }
    names_.insert(name);
  }

  void Checkpoint() override { file_->Checkpoint(); }

  void Commit() override { file_->Commit(); }

 private:
  // Creates the group `name` holding `arrays`; "" when written, else HDF5's reason (the group
  // is then incomplete). Throws IoError when the group cannot be created.
  std::string WriteGroup(const std::string& name, const std::vector<NpyArray>& arrays) {
    const Hdf5Handle lcpl(H5Pcreate(H5P_LINK_CREATE));
    H5Pset_create_intermediate_group(lcpl.get(), 1);
    const Hdf5Handle group(
        H5Gcreate2(file_->get(), name.c_str(), lcpl.get(), H5P_DEFAULT, H5P_DEFAULT));
    if (!group.valid()) {
      throw IoError(options_.output + ": cannot create group '" + name + "': " + Hdf5Reason());
    }
    for (const auto& a : arrays) {
      std::vector<hsize_t> dims(a.shape.begin(), a.shape.end());
      const Hdf5Handle space(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr));
      const Hdf5Handle set(H5Dcreate2(group.get(),
                                      a.name.c_str(),
                                      Hdf5FileType(a.descr),
                                      space.get(),
                                      H5P_DEFAULT,
                                      H5P_DEFAULT,
                                      H5P_DEFAULT));
      if (!set.valid() ||
          (!a.data.empty() &&
           H5Dwrite(
               set.get(), Hdf5NativeType(a.descr), H5S_ALL, H5S_ALL, H5P_DEFAULT, a.data.data()) <
               0)) {
        return Hdf5Reason();
      }
      for (const auto& [key, value] : a.attributes) {
        const Hdf5Handle scalar(H5Screate(H5S_SCALAR));
        const Hdf5Handle attr(H5Acreate2(
            set.get(), key.c_str(), H5T_IEEE_F64LE, scalar.get(), H5P_DEFAULT, H5P_DEFAULT));
        if (!attr.valid() || H5Awrite(attr.get(), H5T_NATIVE_DOUBLE, &value) < 0)
          return Hdf5Reason();
      }
    }
    return "";
  }

  // What --resume reads of `path` (the image groups and the settings), on a read-only handle.
  void ReadForResume(const std::string& path) const {
    const Hdf5Handle file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
    if (!file.valid()) throw IoError(path + ": cannot open: " + Hdf5Reason());
    Hdf5ImageGroups(file.get(), path);
    Hdf5WorkingFile::ReadSettings(file.get(), options_.attributes);
  }

  void WriteRootAttributes() {
    file_->WriteSettings(options_.attributes);
    WriteStringAttribute(file_->get(),
                         "keypoint_convention",
                         "hloc: pixel centres at integer coordinates (x, y); COLMAP = +0.5",
                         options_.output);
  }

  FeatureWriterOptions options_;
  std::unique_ptr<Hdf5WorkingFile> file_;
  std::set<std::string> names_;
};

}  // namespace

std::unique_ptr<FeatureWriter> CreateHdf5Writer(const FeatureWriterOptions& options) {
  return std::make_unique<Hdf5Writer>(options);
}

}  // namespace ness::io
