// SPDX-License-Identifier: MIT
// Writes hloc's matches layout (docs/matching.md) on the HDF5 C API: per pair a group
// "<key>" = MatchPairKey(name0, name1) holding `matches0` int32 [N0] and `matching_scores0`
// float32 [N0]. Written through the output's working file (Hdf5WorkingFile: locked, a copy of
// the existing output when resuming, checkpoints, commit by rename); the matching settings are
// root attributes, compared when resuming. Internal to libness.
#pragma once

#include <cstdint>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "libness/src/io/hdf5_working_file.hpp"
#include "libness/src/io/output_settings.hpp"

namespace ness::io {

class Hdf5MatchesWriter {
 public:
  // Throws IoError (an output that is a directory, locked, unreadable) or InvalidArgument (a
  // resumed output made with other settings). Without Commit() the output keeps its last
  // checkpoint (or its previous content).
  Hdf5MatchesWriter(const std::string& output, bool resume, const Settings& settings);

  // Whether the output holds the pair group `key` (from the resumed file or a Write()).
  bool Contains(const std::string& key) const { return keys_.count(key) > 0; }
  // Adds the group `key`; scores0.size() == matches0.size(). Throws IoError naming the output
  // (the group is then removed).
  void Write(const std::string& key,
             const std::vector<int32_t>& matches0,
             const std::vector<float>& scores0);
  void Checkpoint() { file_->Checkpoint(); }
  void Commit() { file_->Commit(); }
  const std::vector<std::string>& stale_files_removed() const {
    return file_->stale_files_removed();
  }

 private:
  std::string output_;
  std::unique_ptr<Hdf5WorkingFile> file_;
  std::set<std::string> keys_;
};

}  // namespace ness::io
