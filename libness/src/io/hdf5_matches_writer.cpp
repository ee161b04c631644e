// SPDX-License-Identifier: MIT
// Hdf5MatchesWriter (hdf5_matches_writer.hpp).
#include "libness/src/io/hdf5_matches_writer.hpp"

#include <hdf5.h>

#include <filesystem>
#include <system_error>

#include "ness/error.hpp"

#include "libness/src/io/hdf5_handle.hpp"
#include "libness/src/io/hdf5_util.hpp"

namespace ness::io {

namespace {

constexpr const char* kMatchesLeaf = "matches0";

// One 1-D dataset of `n` elements; false when HDF5 refused it.
bool WriteVector(
    hid_t group, const char* name, hid_t file_type, hid_t mem_type, const void* data, size_t n) {
  const hsize_t dims[1] = {n};
  const Hdf5Handle space(H5Screate_simple(1, dims, nullptr));
  const Hdf5Handle set(
      H5Dcreate2(group, name, file_type, space.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
  if (!set.valid()) return false;
  return n == 0 || H5Dwrite(set.get(), mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) >= 0;
}

}  // namespace

Hdf5MatchesWriter::Hdf5MatchesWriter(const std::string& output,
                                     bool resume,
                                     const Settings& settings)
    : output_(output) {
  std::error_code ec;
  if (std::filesystem::is_directory(output, ec)) {
    throw IoError(output + ": is a directory; --output names the HDF5 matches file to write");
  }
  auto read = [&](const std::string& path) {
    const Hdf5Handle file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
    if (!file.valid()) throw IoError(path + ": cannot open: " + Hdf5Reason());
    Hdf5GroupsHolding(file.get(), path, kMatchesLeaf, "pairs");
    Hdf5WorkingFile::ReadSettings(file.get(), settings);
  };
  file_ = std::make_unique<Hdf5WorkingFile>(output, resume, read);
  try {
    if (file_->resumed()) {
      keys_ = Hdf5GroupsHolding(file_->get(), output, kMatchesLeaf, "pairs");
      file_->CheckSettings(settings);
    }
    file_->WriteSettings(settings);
  } catch (...) {
    file_->Abandon();  // the working copy is removed; the output stays as it was
    throw;
  }
}

void Hdf5MatchesWriter::Write(const std::string& key,
                              const std::vector<int32_t>& matches0,
                              const std::vector<float>& scores0) {
  if (!file_->valid()) throw InvalidArgument(output_ + ": Write after Commit");
  if (scores0.size() != matches0.size()) {
    throw InvalidArgument(output_ + ": pair '" + key + "': scores and matches differ in length");
  }
  const hid_t file = file_->get();
  if (H5Lexists(file, key.substr(0, key.find('/')).c_str(), H5P_DEFAULT) > 0 &&
      H5Lexists(file, key.c_str(), H5P_DEFAULT) > 0) {
    H5Ldelete(file, key.c_str(), H5P_DEFAULT);
  }
  const Hdf5Handle lcpl(H5Pcreate(H5P_LINK_CREATE));
  H5Pset_create_intermediate_group(lcpl.get(), 1);
  const Hdf5Handle group(H5Gcreate2(file, key.c_str(), lcpl.get(), H5P_DEFAULT, H5P_DEFAULT));
  if (!group.valid()) {
    throw IoError(output_ + ": cannot create the group '" + key + "': " + Hdf5Reason());
  }
  const bool ok = WriteVector(group.get(),
                              "matches0",
                              H5T_STD_I32LE,
                              H5T_NATIVE_INT32,
                              matches0.data(),
                              matches0.size()) &&
                  WriteVector(group.get(),
                              "matching_scores0",
                              H5T_IEEE_F32LE,
                              H5T_NATIVE_FLOAT,
                              scores0.data(),
                              scores0.size());
  if (!ok) {
    const std::string reason = Hdf5Reason();
    H5Ldelete(file, key.c_str(), H5P_DEFAULT);
    throw IoError(output_ + ": cannot write the matches of '" + key + "': " + reason);
  }
  keys_.insert(key);
}

}  // namespace ness::io
