// SPDX-License-Identifier: MIT
// Reading one input of `ness merge` (see merge_input.hpp): a contained trial read in a child
// process, then the same read in this process.
#include "libness/src/io/merge_input.hpp"

#include <hdf5.h>

#include <filesystem>
#include <system_error>

#include "ness/error.hpp"

#include "libness/src/io/contained_read.hpp"
#include "libness/src/io/hdf5_handle.hpp"
#include "libness/src/io/hdf5_util.hpp"
#include "libness/src/io/output_settings.hpp"

namespace ness::io {

namespace {

namespace fs = std::filesystem;

// The reader of a large shard may legitimately take long (it copies every group once); a
// damaged file that makes libhdf5 loop is stopped after this.
constexpr double kChildReadSeconds = 600;

// The attribute listing the settings keys (as the hdf5 writer records it).
constexpr const char* kSettingsKeys = "ness_settings";

MergeInput ReadOpen(const std::string& path, hid_t file) {
  MergeInput input;
  input.path = path;
  input.names = Hdf5ImageGroups(file, path);
  const std::optional<std::string> listed = ReadStringAttribute(file, kSettingsKeys);
  if (!listed) {
    throw IoError(path + ": records no settings (no '" + kSettingsKeys +
                  "' attribute: not written by ness extract, or by an older one), so ness merge "
                  "cannot check that it matches the other inputs");
  }
  for (const auto& key : SplitKeys(*listed)) {
    const std::optional<std::string> value = ReadStringAttribute(file, key);
    if (!value) {
      throw IoError(path + ": lists the setting '" + key +
                    "' but does not hold it as a string attribute (a damaged file?)");
    }
    input.settings[key] = *value;
  }
  input.keypoint_convention = ReadStringAttribute(file, "keypoint_convention");
  const std::optional<ShardSpec> named = ShardFromPath(path);
  const auto recorded = input.settings.find(kShardSetting);
  if (recorded != input.settings.end()) {
    try {
      input.shard = ParseShard(recorded->second, "its shard setting");
    } catch (const InvalidArgument& e) {
      throw IoError(path + ": " + e.what());
    }
    if (named && ToString(*named) != ToString(*input.shard)) {
      throw IoError(path + ": its name says shard " + ToString(*named) + " but it records shard " +
                    ToString(*input.shard) + " (renamed?); give it its own name back");
    }
  } else {
    input.shard = named;
  }
  return input;
}

// Copies every image group into a file held in memory (one per group, so that memory stays
// that of one image): what the merge does, on a throwaway target.
void TrialCopy(hid_t file, const MergeInput& input) {
  const Hdf5Handle fapl(H5Pcreate(H5P_FILE_ACCESS));
  H5Pset_fapl_core(fapl.get(), 1 << 20, 0);
  const Hdf5Handle lcpl(H5Pcreate(H5P_LINK_CREATE));
  H5Pset_create_intermediate_group(lcpl.get(), 1);
  for (const auto& name : input.names) {
    const Hdf5Handle scratch(H5Fcreate("ness-merge-trial", H5F_ACC_TRUNC, H5P_DEFAULT, fapl.get()));
    if (!scratch.valid()) return;
    H5Ocopy(file, name.c_str(), scratch.get(), name.c_str(), H5P_DEFAULT, lcpl.get());
  }
}

}  // namespace

MergeInput ReadMergeInput(const std::string& path) {
  const Hdf5ErrorsSilenced silenced;
  std::error_code ec;
  const fs::file_status status = fs::status(path, ec);
  if (!fs::exists(status)) throw IoError(path + ": no such file");
  if (fs::is_directory(status)) throw IoError(path + ": is a directory, not an HDF5 file");
  if (!fs::is_regular_file(status)) throw IoError(path + ": not a regular file");
  if (H5Fis_hdf5(path.c_str()) <= 0) {
    throw IoError(path + ": not an HDF5 file (or a damaged one)");
  }
  // libhdf5 can crash on a damaged file (docs/reliability.md, Fuzzing): first in a child.
  CheckReadInChild(
      path,
      "ness merge",
      [&] {
        const Hdf5Handle file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
        if (!file.valid()) return;
        TrialCopy(file.get(), ReadOpen(path, file.get()));
      },
      kChildReadSeconds);
  const Hdf5Handle file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
  if (!file.valid()) throw IoError(path + ": cannot open the HDF5 file: " + Hdf5Reason());
  return ReadOpen(path, file.get());
}

}  // namespace ness::io
