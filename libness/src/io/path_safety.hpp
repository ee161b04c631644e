// SPDX-License-Identifier: MIT
// Checks on the files a run is about to write, made before any of them is written: each lies
// inside its output folder (symlinks resolved), none is one of the run's inputs (same file by
// device and inode), no two are the same file, and none needs a folder where another is a
// file. Internal to libness.
#pragma once

#include <map>
#include <set>
#include <string>
#include <utility>
#include <vector>

namespace ness::io {

class OutputPathChecker {
 public:
  // A file the run reads (images, lists, the model); outputs must never replace it.
  void AddInput(const std::string& path);
  // A file the run writes. `what` names it in messages ("the drawing of 'a.jpg'"); `folder`
  // (may be empty) is the folder it must lie inside.
  void AddOutput(const std::string& path, const std::string& folder, const std::string& what);
  // One message per problem, in the order the outputs were added.
  std::vector<std::string> Problems() const;

 private:
  struct Output {
    std::string path;      // as given
    std::string resolved;  // absolute, symlinks of existing folders resolved
    std::string folder;
    std::string what;
  };
  std::string Resolve(const std::string& path) const;

  std::set<std::pair<unsigned long long, unsigned long long>> input_ids_;  // (device, inode)
  std::vector<Output> outputs_;
  mutable std::map<std::string, std::string> resolved_dirs_;
};

}  // namespace ness::io
