// SPDX-License-Identifier: MIT
// The hloc-layout HDF5 writer on the HDF5 C API. Images are written into a working file,
// "<output>.tmp.*" (a copy of the existing output when resuming); Checkpoint() closes it,
// copies it over <output> (temporary copy, fsync, rename) and reopens it, so that <output> is
// always a complete, readable file holding every image up to the last checkpoint; Commit()
// renames the working file over <output>. The output is locked ("<output>.lock") for the
// writer's lifetime, and working files of runs that ended without cleaning up are removed.
#include <hdf5.h>

#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <set>
#include <system_error>
#include <utility>
#include <vector>

#include "ness/error.hpp"

#include "base/io/atomic_file.hpp"
#include "libness/src/io/contained_read.hpp"
#include "libness/src/io/feature_arrays.hpp"
#include "libness/src/io/hdf5_handle.hpp"
#include "libness/src/io/hdf5_util.hpp"
#include "libness/src/io/output_lock.hpp"
#include "libness/src/io/output_settings.hpp"
#include "libness/src/io/writers.hpp"

namespace ness::io {

namespace {

namespace fs = std::filesystem;

// The attribute listing the keys of the settings (FeatureWriterOptions::attributes).
constexpr const char* kSettingsKeys = "ness_settings";

class Hdf5Writer : public FeatureWriter {
 public:
  explicit Hdf5Writer(const FeatureWriterOptions& options) : options_(options) {
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // errors become exceptions, not stderr dumps
    const std::string& out = options_.output;
    std::error_code ec;
    if (fs::is_directory(out, ec)) {
      throw IoError(out +
                    ": is a directory; --output names the HDF5 file to write (or use --format "
                    "colmap / npz, which write into a directory)");
    }
    lock_ = std::make_unique<OutputLock>(out);
    const fs::path parent = fs::path(out).parent_path();
    stale_ = RemoveStaleTempFiles(
        parent.empty() ? "." : parent.string(), false, fs::path(out).filename().string());
    if (parent.empty()) {
      for (auto& f : stale_) f = fs::path(f).filename().string();  // "x.h5.tmp.1.0", not "./"
    }
    tmp_ = TempPathFor(out);
    if (options_.resume && fs::exists(out, ec)) {
      if (H5Fis_hdf5(out.c_str()) <= 0) {
        throw IoError(out + ": --resume: not an HDF5 file (or a damaged one)");
      }
      // libhdf5 can crash on a damaged file (docs/reliability.md, Fuzzing): the same reads
      // first run in a child process, whose crash is an error naming the file.
      CheckReadInChild(out, "--resume", [&] { ReadForResume(out); });
      fs::copy_file(out, tmp_, fs::copy_options::overwrite_existing, ec);
      if (ec) {
        std::remove(tmp_.c_str());
        throw IoError(out + ": cannot copy for resuming: " + ec.message());
      }
      Open();
      try {
        names_ = Hdf5ImageGroups(file_.get(), out);
      } catch (...) {
        Abandon();  // the working copy is removed; the output stays as it was
        throw;
      }
      CheckSettings();
    } else {
      file_ = Hdf5Handle(H5Fcreate(tmp_.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT));
      if (!file_.valid()) {
        throw IoError(out + ": cannot create the HDF5 file " + tmp_ + ": " + Hdf5Reason());
      }
    }
    try {
      WriteRootAttributes();
    } catch (...) {
      Abandon();
      throw;
    }
  }

  ~Hdf5Writer() override { Abandon(); }

  bool Contains(const std::string& name) const override { return names_.count(name) > 0; }

  std::string PathFor(const std::string&) const override { return options_.output; }

  std::vector<std::string> stale_files_removed() const override { return stale_; }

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
    if (!file_.valid()) throw InvalidArgument(options_.output + ": Write after Commit");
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
    if (H5Lexists(file_.get(), name.c_str(), H5P_DEFAULT) > 0)
      H5Ldelete(file_.get(), name.c_str(), H5P_DEFAULT);
    const std::string reason = WriteGroup(name, arrays);
    if (!reason.empty()) {
      H5Ldelete(file_.get(), name.c_str(), H5P_DEFAULT);
      throw IoError(options_.output + ": cannot write the datasets of '" + name + "': " + reason);
    }
    names_.insert(name);
  }

  void Checkpoint() override {
    if (!file_.valid()) return;
    Close();
    CopyFileAtomic(tmp_, options_.output);
    Open();
  }

  void Commit() override {
    if (!file_.valid()) return;
    Close();
    RenameFile(tmp_, options_.output);
  }

 private:
  // Creates the group `name` holding `arrays`; "" when written, else HDF5's reason (the group
  // is then incomplete). Throws IoError when the group cannot be created.
  std::string WriteGroup(const std::string& name, const std::vector<NpyArray>& arrays) {
    const Hdf5Handle lcpl(H5Pcreate(H5P_LINK_CREATE));
    H5Pset_create_intermediate_group(lcpl.get(), 1);
    const Hdf5Handle group(
        H5Gcreate2(file_.get(), name.c_str(), lcpl.get(), H5P_DEFAULT, H5P_DEFAULT));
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
    }
    return "";
  }

  void Open() {
    file_ = Hdf5Handle(H5Fopen(tmp_.c_str(), H5F_ACC_RDWR, H5P_DEFAULT));
    if (!file_.valid()) {
      const std::string reason = Hdf5Reason();
      std::remove(tmp_.c_str());
      throw IoError(options_.output + ": cannot open the HDF5 file " + tmp_ + ": " + reason);
    }
  }

  // Flushes and closes the working file; throws IoError with HDF5's reason (the working file
  // is then removed; <output> keeps its last checkpoint).
  void Close() {
    const herr_t flushed = H5Fflush(file_.get(), H5F_SCOPE_GLOBAL);
    std::string reason = flushed < 0 ? Hdf5Reason() : "";
    const herr_t closed = file_.Close();
    if (closed < 0 && reason.empty()) reason = Hdf5Reason();
    if (flushed < 0 || closed < 0) {
      std::remove(tmp_.c_str());
      throw IoError(options_.output + ": cannot finish the HDF5 file: " + reason);
    }
  }

  void Abandon() {
    if (file_.valid()) {
      file_.Close();
      std::remove(tmp_.c_str());
    }
  }

  // What --resume reads of `path` (the image groups and the settings), on a read-only handle.
  void ReadForResume(const std::string& path) const {
    const Hdf5Handle file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
    if (!file.valid()) throw IoError(path + ": cannot open: " + Hdf5Reason());
    Hdf5ImageGroups(file.get(), path);
    const std::optional<std::string> listed = ReadStringAttribute(file.get(), kSettingsKeys);
    for (const auto& [key, value] : options_.attributes) {
      (void)value;
      ReadStringAttribute(file.get(), key);
    }
    if (listed) {
      for (const auto& key : SplitKeys(*listed)) ReadStringAttribute(file.get(), key);
    }
  }

  // --resume: the file's settings (the keys it lists and this run's) must equal this run's.
  void CheckSettings() {
    std::vector<std::string> keys;
    for (const auto& [key, value] : options_.attributes) {
      (void)value;
      keys.push_back(key);
    }
    const std::optional<std::string> listed = ReadStringAttribute(file_.get(), kSettingsKeys);
    if (listed) {
      for (const auto& key : SplitKeys(*listed)) keys.push_back(key);
    }
    std::map<std::string, std::optional<std::string>> recorded;
    for (const auto& key : keys) recorded[key] = ReadStringAttribute(file_.get(), key);
    const std::string mismatch =
        CompareSettings(options_.output, keys, recorded, options_.attributes, listed.has_value());
    if (!mismatch.empty()) {
      Abandon();
      throw InvalidArgument(mismatch);
    }
  }

  void WriteRootAttributes() {
    for (const auto& [key, value] : options_.attributes) {
      WriteStringAttribute(file_.get(), key, value, options_.output);
    }
    WriteStringAttribute(
        file_.get(), kSettingsKeys, JoinKeys(options_.attributes), options_.output);
    WriteStringAttribute(file_.get(),
                         "keypoint_convention",
                         "hloc: pixel centres at integer coordinates (x, y); COLMAP = +0.5",
                         options_.output);
  }

  FeatureWriterOptions options_;
  std::unique_ptr<OutputLock> lock_;
  std::vector<std::string> stale_;
  std::string tmp_;
  Hdf5Handle file_;
  std::set<std::string> names_;
};

}  // namespace

std::unique_ptr<FeatureWriter> CreateHdf5Writer(const FeatureWriterOptions& options) {
  return std::make_unique<Hdf5Writer>(options);
}

}  // namespace ness::io
