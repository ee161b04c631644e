// SPDX-License-Identifier: MIT
// The checks of `ness merge` across its inputs, made before anything is written (see
// merge_checks.hpp).
#include "libness/src/io/merge_checks.hpp"

#include <algorithm>
#include <map>
#include <set>
#include <string>

#include "ness/error.hpp"
#include "ness/shard.hpp"

namespace ness::io {

namespace {

// Problems listed in one message: the first 10 and a count.
void ThrowList(const std::string& what, const std::vector<std::string>& problems) {
  std::string message = what;
  const size_t shown = std::min<size_t>(problems.size(), 10);
  for (size_t i = 0; i < shown; ++i) message += "\n  " + problems[i];
  if (problems.size() > shown) {
    message += "\n  and " + std::to_string(problems.size() - shown) + " more";
  }
  throw InvalidArgument(message);
}

// The settings of `b` against those of `a`, the shard left out: "" when equal, else each
// differing setting.
std::string SettingsDifference(const MergeInput& a, const MergeInput& b) {
  std::set<std::string> keys;
  for (const auto* in : {&a, &b}) {
    for (const auto& [key, value] : in->settings) {
      (void)value;
      if (key != kShardSetting) keys.insert(key);
    }
  }
  std::string out;
  for (const auto& key : keys) {
    const auto x = a.settings.find(key);
    const auto y = b.settings.find(key);
    const std::string vx = x == a.settings.end() ? "(none)" : x->second;
    const std::string vy = y == b.settings.end() ? "(none)" : y->second;
    if (vx != vy) out += (out.empty() ? "" : ", ") + key + " = " + vx + " vs " + vy;
  }
  return out;
}

}  // namespace

void CheckSettings(const std::vector<MergeInput>& inputs) {
  std::vector<std::string> problems;
  for (size_t i = 1; i < inputs.size(); ++i) {
    const std::string d = SettingsDifference(inputs[0], inputs[i]);
    if (!d.empty()) problems.push_back(inputs[0].path + " vs " + inputs[i].path + ": " + d);
  }
  if (!problems.empty()) {
    ThrowList(
        "the inputs were made with different settings (ness merge joins only outputs of the "
        "same settings; the shard may differ):",
        problems);
  }
}

// Shards: one N, each K once, none missing (unless allowed), every image in its own shard.
void CheckShards(const std::vector<MergeInput>& inputs,
                 bool allow_missing,
                 int* shard_count,
                 std::vector<int>* missing_shards) {
  const MergeInput* first = nullptr;
  std::map<int, const MergeInput*> by_index;
  std::vector<std::string> problems;
  for (const auto& in : inputs) {
    if (!in.shard) continue;
    if (!first) first = &in;
    if (in.shard->count != first->shard->count) {
      throw InvalidArgument("the inputs are shards of different splits: " + first->path +
                            " is shard " + ToString(*first->shard) + ", " + in.path + " is shard " +
                            ToString(*in.shard) + "; merge the shards of one --shard K/N run");
    }
    const auto [it, fresh] = by_index.emplace(in.shard->index, &in);
    if (!fresh) {
      throw InvalidArgument("shard " + ToString(*in.shard) +
                            " is given twice: " + it->second->path + " and " + in.path);
    }
    for (const auto& name : in.names) {
      const int k = ShardOf(name, in.shard->count);
      if (k != in.shard->index) {
        problems.push_back("image '" + name + "' in " + in.path + " (shard " + ToString(*in.shard) +
                           ") hashes to shard " + std::to_string(k));
      }
    }
  }
  if (!problems.empty()) {
    ThrowList(
        "images in a shard they do not belong to (ness/shard.hpp: FNV-1a 64 of the name modulo "
        "N; made by another program, or files renamed?):",
        problems);
  }
  if (!first) return;
  *shard_count = first->shard->count;
  std::string missing;
  for (int k = 0; k < first->shard->count; ++k) {
    if (by_index.count(k)) continue;
    missing_shards->push_back(k);
    if (missing_shards->size() <= 20) {
      missing += (missing.empty() ? "" : ", ") + std::to_string(k);
    }
  }
  if (missing_shards->size() > 20) {
    missing += " and " + std::to_string(missing_shards->size() - 20) + " more";
  }
  if (!missing_shards->empty() && !allow_missing) {
    throw InvalidArgument(std::to_string(missing_shards->size()) + " of the " +
                          std::to_string(first->shard->count) + " shards are not among the " +
                          "inputs (K = " + missing +
                          " of N = " + std::to_string(first->shard->count) +
                          "); give every shard, or merge without them with --allow-missing");
  }
}

// No image in two inputs; no image that would nest inside another's group ('/' nests groups).
void CheckNames(const std::vector<MergeInput>& inputs) {
  std::map<std::string, const std::string*> source;
  std::vector<std::string> problems;
  for (const auto& in : inputs) {
    for (const auto& name : in.names) {
      const auto [it, fresh] = source.emplace(name, &in.path);
      if (!fresh) {
        problems.push_back("image '" + name + "' is in both " + *it->second + " and " + in.path);
      }
    }
  }
  if (!problems.empty()) {
    ThrowList(std::to_string(problems.size()) +
                  " image name(s) in more than one input (each image must come from one input):",
              problems);
  }
  for (const auto& [name, path] : source) {
    for (size_t slash = name.find('/'); slash != std::string::npos;
         slash = name.find('/', slash + 1)) {
      const auto outer = source.find(name.substr(0, slash));
      if (outer != source.end()) {
        problems.push_back("image '" + name + "' (" + *path + ") would be a group inside image '" +
                           outer->first + "' (" + *outer->second + ")");
        break;
      }
    }
  }
  if (!problems.empty()) {
    ThrowList(
        "image names that cannot be written side by side (a '/' in a name nests HDF5 groups):",
        problems);
  }
}

}  // namespace ness::io
