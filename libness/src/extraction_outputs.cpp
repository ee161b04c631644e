// SPDX-License-Identifier: MIT
// Where an extraction run writes (score maps, NeSS maps, drawings) and the check, made before
// any work, that none of those files or the writer's replaces an input, leaves its folder or
// collides with another (ness/extraction.hpp: CheckExtractionOutputs).
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "ness/error.hpp"
#include "ness/extraction.hpp"

#include "libness/src/io/feature_arrays.hpp"
#include "libness/src/io/path_safety.hpp"

namespace ness {

namespace fs = std::filesystem;

std::string ScoreMapPath(const ExtractionOptions& options, const std::string& name) {
  return (fs::path(options.save_maps_dir) / (name + ".npy")).string();
}

std::string NessMapPath(const ExtractionOptions& options, const std::string& name) {
  return (fs::path(options.save_maps_dir) / (name + ".ness.npy")).string();
}

std::string DrawingPath(const ExtractionOptions& options, const std::string& name) {
  return (fs::path(options.draw_dir) / fs::path(name).replace_extension(".png")).string();
}

void CheckExtractionOutputs(const std::vector<ImageEntry>& images,
                            const FeatureWriter& writer,
                            const ExtractionOptions& options) {
  std::vector<std::string> problems;
  io::OutputPathChecker checker;
  for (const auto& e : images) checker.AddInput(e.path);
  for (const auto& f : options.protected_files) checker.AddInput(f);
  std::vector<std::string> names;
  std::map<std::string, std::string> path_of;
  for (const auto& e : images) {
    if (!e.error.empty() || (options.resume && writer.Contains(e.name))) continue;
    try {
      io::CheckImageName(e.name);
    } catch (const InvalidArgument& error) {
      problems.push_back(e.path + ": " + error.what());
      continue;
    }
    names.push_back(e.name);
    path_of[e.name] = e.path;
  }
  for (const auto& name : names) {
    const std::string quoted = "'" + name + "'";
    if (!options.save_maps_dir.empty()) {
      checker.AddOutput(
          ScoreMapPath(options, name), options.save_maps_dir, "the score map of " + quoted);
      checker.AddOutput(
          NessMapPath(options, name), options.save_maps_dir, "the NeSS map of " + quoted);
    }
    if (!options.draw_dir.empty()) {
      checker.AddOutput(DrawingPath(options, name), options.draw_dir, "the drawing of " + quoted);
    }
  }
  for (const auto& f : writer.PlannedFiles(names)) checker.AddOutput(f.path, f.folder, f.what);
  // The folders must be writable (a read-only file system refuses even root): checked on the
  // nearest folder that exists, so that nothing is created for the check.
  for (const std::string& dir : {options.save_maps_dir, options.draw_dir}) {
    if (dir.empty()) continue;
    std::error_code ec;
    fs::path existing = fs::absolute(dir, ec);
    while (!existing.empty() && !fs::exists(existing, ec) && existing != existing.parent_path()) {
      existing = existing.parent_path();
    }
    if (!fs::is_directory(existing, ec)) {
      problems.push_back(dir + ": " + existing.string() + " is not a directory");
    } else if (::access(existing.c_str(), W_OK) != 0) {
      problems.push_back(dir + ": cannot be written (" + existing.string() + ": " +
                         std::strerror(errno) + ")");
    }
  }
  for (auto& p : checker.Problems()) problems.push_back(std::move(p));
  auto source = [&](const std::string& name) {
    const auto it = path_of.find(name);
    return it != path_of.end() ? it->second : "already in " + writer.PathFor(name);
  };
  for (const auto& [name, other] : writer.NameConflicts(names)) {
    problems.push_back("image '" + name + "' (" + source(name) +
                       ") would be a group inside image '" + other + "' (" + source(other) +
                       "): a '/' in a name nests HDF5 groups, so writing one would delete the "
                       "other; rename one of them, or use --format npz");
  }
  if (problems.empty()) return;
  std::string message = "nothing was written, because the outputs of this run are unsafe:";
  const size_t shown = std::min<size_t>(problems.size(), 10);
  for (size_t i = 0; i < shown; ++i) message += "\n  " + problems[i];
  if (problems.size() > shown) {
    message += "\n  and " + std::to_string(problems.size() - shown) + " more";
  }
  throw InvalidArgument(message);
}

}  // namespace ness
