// SPDX-License-Identifier: MIT
// Hdf5WorkingFile (hdf5_working_file.hpp) on the HDF5 C API and base/io/atomic_file.hpp.
#include "libness/src/io/hdf5_working_file.hpp"

#include <cstdio>
#include <filesystem>
#include <map>
#include <optional>
#include <system_error>

#include "ness/error.hpp"

#include "base/io/atomic_file.hpp"
#include "libness/src/io/contained_read.hpp"
#include "libness/src/io/hdf5_util.hpp"

namespace ness::io {

namespace {

namespace fs = std::filesystem;

// The attribute listing the keys of the settings.
constexpr const char* kSettingsKeys = "ness_settings";

}  // namespace

Hdf5WorkingFile::Hdf5WorkingFile(const std::string& output,
                                 bool resume,
                                 const std::function<void(const std::string& path)>& check_read)
    : output_(output) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // errors become exceptions, not stderr dumps
  lock_ = std::make_unique<OutputLock>(output_);
  const fs::path parent = fs::path(output_).parent_path();
  stale_ = RemoveStaleTempFiles(
      parent.empty() ? "." : parent.string(), false, fs::path(output_).filename().string());
  if (parent.empty()) {
    for (auto& f : stale_) f = fs::path(f).filename().string();  // "x.h5.tmp.1.0", not "./"
  }
  tmp_ = TempPathFor(output_);
  std::error_code ec;
  if (resume && fs::exists(output_, ec)) {
    if (H5Fis_hdf5(output_.c_str()) <= 0) {
      throw IoError(output_ + ": --resume: not an HDF5 file (or a damaged one)");
    }
    // libhdf5 can crash on a damaged file (docs/reliability.md, Fuzzing): the same reads
    // first run in a child process, whose crash is an error naming the file.
    if (check_read) CheckReadInChild(output_, "--resume", [&] { check_read(output_); });
    fs::copy_file(output_, tmp_, fs::copy_options::overwrite_existing, ec);
    if (ec) {
      std::remove(tmp_.c_str());
      throw IoError(output_ + ": cannot copy for resuming: " + ec.message());
    }
    Open();
    resumed_ = true;
  } else {
    file_ = Hdf5Handle(H5Fcreate(tmp_.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT));
    if (!file_.valid()) {
      throw IoError(output_ + ": cannot create the HDF5 file " + tmp_ + ": " + Hdf5Reason());
    }
  }
}

Hdf5WorkingFile::~Hdf5WorkingFile() { Abandon(); }

void Hdf5WorkingFile::Checkpoint() {
  if (!file_.valid()) return;
  Close();
  CopyFileAtomic(tmp_, output_);
  Open();
}

void Hdf5WorkingFile::Commit() {
  if (!file_.valid()) return;
  Close();
  RenameFile(tmp_, output_);
}

void Hdf5WorkingFile::Abandon() {
  if (file_.valid()) {
    file_.Close();
    std::remove(tmp_.c_str());
  }
}

void Hdf5WorkingFile::Open() {
  file_ = Hdf5Handle(H5Fopen(tmp_.c_str(), H5F_ACC_RDWR, H5P_DEFAULT));
  if (!file_.valid()) {
    const std::string reason = Hdf5Reason();
    std::remove(tmp_.c_str());
    throw IoError(output_ + ": cannot open the HDF5 file " + tmp_ + ": " + reason);
  }
}

// Flushes and closes the working file; throws IoError with HDF5's reason (the working file is
// then removed; <output> keeps its last checkpoint).
void Hdf5WorkingFile::Close() {
  const herr_t flushed = H5Fflush(file_.get(), H5F_SCOPE_GLOBAL);
  std::string reason = flushed < 0 ? Hdf5Reason() : "";
  const herr_t closed = file_.Close();
  if (closed < 0 && reason.empty()) reason = Hdf5Reason();
  if (flushed < 0 || closed < 0) {
    std::remove(tmp_.c_str());
    throw IoError(output_ + ": cannot finish the HDF5 file: " + reason);
  }
}

void Hdf5WorkingFile::WriteSettings(const Settings& settings) {
  for (const auto& [key, value] : settings) {
    WriteStringAttribute(file_.get(), key, value, output_);
  }
  WriteStringAttribute(file_.get(), kSettingsKeys, JoinKeys(settings), output_);
}

void Hdf5WorkingFile::CheckSettings(const Settings& settings) {
  std::vector<std::string> keys;
  for (const auto& [key, value] : settings) {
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
      CompareSettings(output_, keys, recorded, settings, listed.has_value());
  if (!mismatch.empty()) {
    Abandon();
    throw InvalidArgument(mismatch);
  }
}

void Hdf5WorkingFile::ReadSettings(hid_t file, const Settings& settings) {
  const std::optional<std::string> listed = ReadStringAttribute(file, kSettingsKeys);
  for (const auto& [key, value] : settings) {
    (void)value;
    ReadStringAttribute(file, key);
  }
  if (listed) {
    for (const auto& key : SplitKeys(*listed)) ReadStringAttribute(file, key);
  }
}

}  // namespace ness::io
