// SPDX-License-Identifier: MIT
// Lookup of embedded kernel files, reading them from disk instead, and include resolution.
#include "host/kernel_registry.hpp"

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <set>
#include <sstream>

#include "ness/error.hpp"

#include "host/util/sha256.hpp"

namespace ness::host {
namespace {

std::string EffectiveDir(const std::string& kernel_dir) {
  if (!kernel_dir.empty()) return kernel_dir;
  if (const char* env = std::getenv("NESS_KERNEL_DIR"); env != nullptr && *env != '\0') return env;
#ifdef NESS_DEFAULT_KERNEL_DIR
  return NESS_DEFAULT_KERNEL_DIR;  // configured with -DNESS_KERNELS_FROM_DISK=ON
#else
  return "";
#endif
}

std::string ReadRaw(const std::string& name, const std::string& dir) {
  if (dir.empty()) {
    const EmbeddedKernelFile* f = FindEmbeddedKernel(name);
    if (f == nullptr) throw IoError("kernel file '" + name + "' is not embedded in this binary");
    return std::string(f->text, static_cast<size_t>(f->length));
  }
  const std::string path = dir + "/" + name;
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError("cannot read kernel file " + path);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

void Resolve(const std::string& name,
             const std::string& dir,
             std::set<std::string>* seen,
             std::string* out) {
  if (!seen->insert(name).second) return;
  std::istringstream lines(ReadRaw(name, dir));
  std::string line;
  while (std::getline(lines, line)) {
    const auto first = line.find_first_not_of(" \t");
    if (first != std::string::npos && line.compare(first, 8, "#include") == 0) {
      const auto open = line.find('"', first);
      const auto close = open == std::string::npos ? open : line.find('"', open + 1);
      if (close != std::string::npos) {
        Resolve(line.substr(open + 1, close - open - 1), dir, seen, out);
        continue;
      }
    }
    out->append(line).push_back('\n');
  }
}

}  // namespace

const EmbeddedKernelFile* FindEmbeddedKernel(const std::string& name) {
  for (int i = 0; i < kNumEmbeddedKernelFiles; ++i) {
    if (name == kEmbeddedKernelFiles[i].name) return &kEmbeddedKernelFiles[i];
  }
  return nullptr;
}

std::vector<std::string> ListKernelPrograms() {
  std::vector<std::string> names;
  for (int i = 0; i < kNumEmbeddedKernelFiles; ++i) {
    const std::string name = kEmbeddedKernelFiles[i].name;
    if (name.size() > 3 && name.compare(name.size() - 3, 3, ".cl") == 0) names.push_back(name);
  }
  std::sort(names.begin(), names.end());
  return names;
}

KernelSource LoadKernelSource(const std::string& name, const std::string& kernel_dir) {
  KernelSource source;
  const std::string dir = EffectiveDir(kernel_dir);
  source.name = name;
  source.origin = dir.empty() ? "embedded" : dir;
  source.text = kProgramPrelude;
  std::set<std::string> seen;
  Resolve(name, dir, &seen, &source.text);
  source.sha256 = Sha256Hex(source.text);
  return source;
}

}  // namespace ness::host
