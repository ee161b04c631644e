// SPDX-License-Identifier: MIT
// The checks of `ness merge` across its inputs (ness/feature_merge.hpp), made before anything is
// written; each throws InvalidArgument naming the files and the problem (lists: the first 10 and
// a count). Internal to libness.
#pragma once

#include <vector>

#include "libness/src/io/merge_input.hpp"

namespace ness::io {

// Every input records the settings of the first, the shard left out; else each difference.
void CheckSettings(const std::vector<MergeInput>& inputs);

// The inputs that are shards: one N, each K once, every K present (unless `allow_missing`),
// every image in the shard its name hashes to. Sets *shard_count (0 without shards) and
// *missing_shards (the K not given).
void CheckShards(const std::vector<MergeInput>& inputs,
                 bool allow_missing,
                 int* shard_count,
                 std::vector<int>* missing_shards);

// No image in two inputs; no image that would nest inside another's group ('/' nests groups).
void CheckNames(const std::vector<MergeInput>& inputs);

}  // namespace ness::io
