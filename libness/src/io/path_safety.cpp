// SPDX-License-Identifier: MIT
// OutputPathChecker (see path_safety.hpp). Folders are resolved once each (weakly_canonical),
// so that checking the outputs of a large collection costs one stat per file.
#include "libness/src/io/path_safety.hpp"

#include <sys/stat.h>

#include <filesystem>
#include <system_error>
#include <unordered_map>

namespace ness::io {

namespace fs = std::filesystem;

namespace {

bool Inside(const std::string& path, const std::string& folder) {
  if (folder == "/") return path.size() > 1 && path[0] == '/';
  return path.size() > folder.size() && path.compare(0, folder.size(), folder) == 0 &&
         path[folder.size()] == '/';
}

}  // namespace

void OutputPathChecker::AddInput(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0) input_ids_.insert({st.st_dev, st.st_ino});
}

std::string OutputPathChecker::Resolve(const std::string& path) const {
  std::error_code ec;
  const fs::path absolute = fs::absolute(path, ec).lexically_normal();
  const std::string parent = absolute.parent_path().string();
  auto it = resolved_dirs_.find(parent);
  if (it == resolved_dirs_.end()) {
    fs::path resolved = fs::weakly_canonical(parent, ec);
    if (ec) resolved = parent;
    it = resolved_dirs_.emplace(parent, resolved.lexically_normal().string()).first;
  }
  return (fs::path(it->second) / absolute.filename()).string();
}

void OutputPathChecker::AddOutput(const std::string& path,
                                  const std::string& folder,
                                  const std::string& what) {
  outputs_.push_back({path, Resolve(path), folder, what});
}

std::vector<std::string> OutputPathChecker::Problems() const {
  std::vector<std::string> problems;
  std::unordered_map<std::string, size_t> by_path;
  by_path.reserve(outputs_.size());
  std::unordered_map<std::string, std::string> folders;  // as given -> resolved
  for (size_t i = 0; i < outputs_.size(); ++i) {
    const Output& o = outputs_[i];
    const std::string named = o.what + " (" + o.path + ")";
    if (!o.folder.empty()) {
      auto f = folders.find(o.folder);
      if (f == folders.end()) {
        std::error_code ec;
        std::string folder =
            fs::weakly_canonical(fs::absolute(o.folder, ec), ec).lexically_normal().string();
        while (folder.size() > 1 && folder.back() == '/') folder.pop_back();
        f = folders.emplace(o.folder, folder).first;
      }
      if (!Inside(o.resolved, f->second)) {
        problems.push_back(named + " lies outside " + o.folder + " (through a symbolic link?)");
        continue;
      }
    }
    struct stat st {};
    if (::lstat(o.resolved.c_str(), &st) == 0) {
      if (S_ISDIR(st.st_mode)) {
        problems.push_back(named + " exists and is a directory");
        continue;
      }
      struct stat target {};
      if (::stat(o.resolved.c_str(), &target) == 0 &&
          input_ids_.count({target.st_dev, target.st_ino})) {
        problems.push_back(named + " would replace the input " + o.resolved +
                           "; choose an output folder apart from the inputs");
        continue;
      }
    }
    const auto [it, fresh] = by_path.emplace(o.resolved, i);
    if (!fresh) {
      problems.push_back(o.what + " and " + outputs_[it->second].what + " would both be " + o.path +
                         "; rename one of the images or use another output folder");
    }
  }
  // A file where another output needs a folder: a/b.png against a/b.png/c.png.
  for (const Output& o : outputs_) {
    for (fs::path p = fs::path(o.resolved).parent_path(); p.has_relative_path();
         p = p.parent_path()) {
      const auto it = by_path.find(p.string());
      if (it != by_path.end()) {
        const Output& file = outputs_[it->second];
        problems.push_back(o.what + " (" + o.path + ") would lie inside " + file.what + " (" +
                           file.path + "), which is a file");
        break;
      }
    }
  }
  return problems;
}

}  // namespace ness::io
