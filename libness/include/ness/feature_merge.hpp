// SPDX-License-Identifier: MIT
// `ness merge`: joins HDF5 feature files of `ness extract` (the shards of a `--shard K/N` run,
// or any outputs of the same settings) into one file holding every image group, as one
// unsharded run would have written it (docs/extraction.md, section Sharding).
#pragma once

#include <map>
#include <string>
#include <vector>

#include "ness/progress.hpp"

namespace ness {

struct FeatureMergeOptions {
  // HDF5 feature files (`ness extract --format hdf5`), at least one, each given once.
  std::vector<std::string> inputs;
  // The merged HDF5 file: written to "<output>.tmp.*", then renamed over it (an existing file
  // is replaced only at the end, when everything was copied). Must be none of the inputs.
  std::string output;
  // Merge although some shards of the split are not among the inputs (they are listed in
  // FeatureMergeSummary::missing_shards); otherwise that is an error.
  bool allow_missing_shards = false;

  bool Check(std::string* error) const;
};

struct FeatureMergeSummary {
  int inputs = 0;
  long long images = 0;             // image groups in the output
  int shard_count = 0;              // N of the shards merged; 0 when no input is a shard
  std::vector<int> missing_shards;  // the K not given (only with allow_missing_shards)
  // The settings recorded in the output: those every input shares (the shard left out), so
  // that `ness extract --resume` with the settings of the shards' runs accepts the output.
  std::map<std::string, std::string> settings;
};

// Checks every input before writing anything, then copies the image groups (H5Ocopy: every
// dataset, its layout and attributes as they are) into the output, inputs in the order given.
// An input's shard is its recorded `shard` setting, else the ".<K>-of-<N>" of its file name.
// Throws
//  - InvalidArgument: invalid options; the output is one of the inputs (the same file); inputs
//    whose settings differ (naming each differing setting; the shard is not compared); an
//    image name in two inputs, or a name that would nest inside another's group (all such
//    names listed, the first 10 and a count); shards of different N, a shard given twice, a
//    missing shard (unless allow_missing_shards), an image in a shard its name does not hash
//    to (ness/shard.hpp);
//  - IoError naming the file: an input being written (by `ness extract`: its lock
//    "<input>.lock" is held), missing, unreadable, not HDF5, recording no settings
//    (not written by `ness extract`), or damaged (its reads run in a child process first, so
//    that a crash of libhdf5 becomes this error: docs/reliability.md, section Fuzzing); the
//    output cannot be written or is being written by another process (its lock
//    "<output>.lock").
// `progress`, when set, gets one line per input.
FeatureMergeSummary MergeFeatureFiles(const FeatureMergeOptions& options,
                                      const ProgressCallback& progress = {});

}  // namespace ness
