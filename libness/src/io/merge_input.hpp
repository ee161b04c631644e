// SPDX-License-Identifier: MIT
// One input of `ness merge` (ness/feature_merge.hpp): what it holds (image names, recorded
// settings, shard), read so that a damaged file is an error naming it, never a crash of the
// process. Internal to libness.
#pragma once

#include <map>
#include <optional>
#include <set>
#include <string>

#include "ness/shard.hpp"

namespace ness::io {

struct MergeInput {
  std::string path;
  std::set<std::string> names;                  // image groups ("a/b.jpg")
  std::map<std::string, std::string> settings;  // the keys listed in `ness_settings`
  std::optional<std::string> keypoint_convention;
  std::optional<ShardSpec> shard;  // recorded `shard` setting, else from the file name
};

// The `shard` setting, recorded by `ness extract --shard` (ness_settings lists it).
constexpr const char* kShardSetting = "shard";

// Reads `path`. Its reads, and a trial copy of every image group into a file in memory (the
// copy `ness merge` makes), run in a child process first (contained_read.hpp), so that a crash
// of libhdf5 on a damaged file is an IoError naming it. Throws IoError naming the file when it
// is missing, not a regular file, not HDF5, damaged, records no settings, or its file name and
// recorded shard disagree.
MergeInput ReadMergeInput(const std::string& path);

}  // namespace ness::io
