// SPDX-License-Identifier: MIT
// Shards of an image collection by a hash of the image names, and the shard output names (see
// ness/shard.hpp).
#include "ness/shard.hpp"

#include <cctype>
#include <filesystem>

#include "ness/error.hpp"

namespace ness {

namespace {

// Decimal digits only, at most 7 of them (kMaxShards has 7); -1 otherwise.
long ParseCount(const std::string& text) {
  if (text.empty() || text.size() > 7) return -1;
  long value = 0;
  for (const char c : text) {
    if (!std::isdigit(static_cast<unsigned char>(c))) return -1;
    value = value * 10 + (c - '0');
  }
  return value;
}

}  // namespace

bool ShardSpec::Check(std::string* error) const {
  if (count < 1 || count > kMaxShards) {
    if (error) {
      *error = "Invalid ShardSpec::count = " + std::to_string(count) +
               ". Violated constraint: count in [1, " + std::to_string(kMaxShards) + "]";
    }
    return false;
  }
  if (index < 0 || index >= count) {
    if (error) {
      *error = "Invalid ShardSpec::index = " + std::to_string(index) +
               ". Violated constraint: index in [0, count - 1 = " + std::to_string(count - 1) + "]";
    }
    return false;
  }
  return true;
}

std::string ToString(const ShardSpec& shard) {
  return std::to_string(shard.index) + "/" + std::to_string(shard.count);
}

ShardSpec ParseShard(const std::string& text, const std::string& option) {
  const std::string prefix = option + " = '" + text + "': ";
  const size_t slash = text.find('/');
  if (slash == std::string::npos) {
    throw InvalidArgument(prefix + "expected K/N (shard K of N, 0 <= K < N), e.g. 0/4");
  }
  const long k = ParseCount(text.substr(0, slash));
  const long n = ParseCount(text.substr(slash + 1));
  if (k < 0 || n < 0) {
    throw InvalidArgument(prefix + "K and N must be decimal integers (K/N, e.g. 0/4)");
  }
  if (n < 1 || n > kMaxShards) {
    throw InvalidArgument(prefix + "N must be in [1, " + std::to_string(kMaxShards) + "]");
  }
  if (k >= n) {
    throw InvalidArgument(prefix + "K must be in [0, N - 1] = [0, " + std::to_string(n - 1) +
                          "] (shards are numbered from 0, as Slurm array tasks 0-" +
                          std::to_string(n - 1) + ")");
  }
  return ShardSpec{static_cast<int>(k), static_cast<int>(n)};
}

uint64_t ShardHash(const std::string& name) {
  uint64_t hash = 14695981039346656037ULL;
  for (const char c : name) {
    hash ^= static_cast<unsigned char>(c);
    hash *= 1099511628211ULL;
  }
  return hash;
}

int ShardOf(const std::string& name, int count) {
  if (count < 1) throw InvalidArgument("ShardOf: count = " + std::to_string(count) + " < 1");
  return static_cast<int>(ShardHash(name) % static_cast<uint64_t>(count));
}

std::vector<ImageEntry> SelectShard(const std::vector<ImageEntry>& images, const ShardSpec& shard) {
  std::string error;
  if (!shard.Check(&error)) throw InvalidArgument(error);
  if (!shard.sharded()) return images;
  std::vector<ImageEntry> selected;
  for (const auto& e : images) {
    if (ShardOf(e.name.empty() ? e.path : e.name, shard.count) == shard.index) {
      selected.push_back(e);
    }
  }
  return selected;
}

std::string ShardedOutputPath(const std::string& output, const ShardSpec& shard) {
  const std::filesystem::path path(output);
  if (!shard.sharded() || path.filename().empty()) return output;
  const std::string tag = "." + std::to_string(shard.index) + "-of-" + std::to_string(shard.count);
  std::filesystem::path renamed = path.parent_path();
  renamed /= path.stem().string() + tag + path.extension().string();
  return renamed.string();
}

std::optional<ShardSpec> ShardFromPath(const std::string& path) {
  // The ".<K>-of-<N>" before the extension, or the extension itself (a name without one).
  const std::filesystem::path name = std::filesystem::path(path).filename();
  for (const std::string& part : {name.stem().extension().string(), name.extension().string()}) {
    const size_t of = part.find("-of-");
    if (part.size() < 2 || of == std::string::npos) continue;
    const long k = ParseCount(part.substr(1, of - 1));
    const long n = ParseCount(part.substr(of + 4));
    if (k < 0 || n < 1 || n > kMaxShards || k >= n) continue;
    return ShardSpec{static_cast<int>(k), static_cast<int>(n)};
  }
  return std::nullopt;
}

}  // namespace ness
