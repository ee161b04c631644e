// SPDX-License-Identifier: MIT
// MergeFeatureFiles (ness/feature_merge.hpp): every input read and checked (settings, shards,
// image names) before anything is written, then the image groups copied with H5Ocopy into a
// working file "<output>.tmp.*" that is renamed over the output at the end.
#include "ness/feature_merge.hpp"

#include <hdf5.h>
#include <sys/stat.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <set>
#include <system_error>

#include "ness/error.hpp"
#include "ness/shard.hpp"

#include "base/io/atomic_file.hpp"
#include "base/util/check_options.hpp"
#include "libness/src/io/hdf5_handle.hpp"
#include "libness/src/io/hdf5_util.hpp"
#include "libness/src/io/merge_input.hpp"
#include "libness/src/io/output_lock.hpp"
#include "libness/src/io/output_settings.hpp"

namespace ness {

namespace {

namespace fs = std::filesystem;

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

// The output must not be an input: the same path, or the same file by device and inode.
void CheckOutputIsNoInput(const FeatureMergeOptions& options) {
  std::error_code ec;
  const fs::path out = fs::weakly_canonical(fs::absolute(options.output, ec), ec);
  struct stat out_stat {};
  const bool out_exists = ::stat(options.output.c_str(), &out_stat) == 0;
  if (out_exists && S_ISDIR(out_stat.st_mode)) {
    throw IoError(options.output + ": is a directory; --output names the HDF5 file to write");
  }
  for (const auto& input : options.inputs) {
    struct stat in_stat {};
    const bool same_file = out_exists && ::stat(input.c_str(), &in_stat) == 0 &&
                           in_stat.st_dev == out_stat.st_dev && in_stat.st_ino == out_stat.st_ino;
    std::error_code iec;
    const fs::path in = fs::weakly_canonical(fs::absolute(input, iec), iec);
    if (same_file || (!out.empty() && in == out)) {
      throw InvalidArgument("the output " + options.output + " is the input " + input +
                            "; ness merge never replaces an input: choose another output");
    }
  }
}

// The settings of `b` against those of `a`, the shard left out: "" when equal, else each
// differing setting.
std::string SettingsDifference(const io::MergeInput& a, const io::MergeInput& b) {
  std::set<std::string> keys;
  for (const auto* in : {&a, &b}) {
    for (const auto& [key, value] : in->settings) {
      (void)value;
      if (key != io::kShardSetting) keys.insert(key);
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

void CheckSettings(const std::vector<io::MergeInput>& inputs) {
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
void CheckShards(const std::vector<io::MergeInput>& inputs,
                 bool allow_missing,
                 FeatureMergeSummary* summary) {
  const io::MergeInput* first = nullptr;
  std::map<int, const io::MergeInput*> by_index;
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
  summary->shard_count = first->shard->count;
  std::string missing;
  for (int k = 0; k < first->shard->count; ++k) {
    if (by_index.count(k)) continue;
    summary->missing_shards.push_back(k);
    if (summary->missing_shards.size() <= 20) {
      missing += (missing.empty() ? "" : ", ") + std::to_string(k);
    }
  }
  if (summary->missing_shards.size() > 20) {
    missing += " and " + std::to_string(summary->missing_shards.size() - 20) + " more";
  }
  if (!summary->missing_shards.empty() && !allow_missing) {
    throw InvalidArgument(std::to_string(summary->missing_shards.size()) + " of the " +
                          std::to_string(first->shard->count) + " shards are not among the " +
                          "inputs (K = " + missing +
                          " of N = " + std::to_string(first->shard->count) +
                          "); give every shard, or merge without them with --allow-missing");
  }
}

// No image in two inputs; no image that would nest inside another's group ('/' nests groups).
void CheckNames(const std::vector<io::MergeInput>& inputs) {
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

// The working file, removed unless committed.
class WorkingFile {
 public:
  explicit WorkingFile(std::string output)
      : output_(std::move(output)), tmp_(io::TempPathFor(output_)) {
    file_ = io::Hdf5Handle(H5Fcreate(tmp_.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT));
    if (!file_.valid()) {
      throw IoError(output_ + ": cannot create the HDF5 file " + tmp_ + ": " + io::Hdf5Reason());
    }
  }
  ~WorkingFile() {
    if (committed_) return;
    file_.Close();
    std::remove(tmp_.c_str());
  }
  WorkingFile(const WorkingFile&) = delete;
  WorkingFile& operator=(const WorkingFile&) = delete;

  hid_t get() const { return file_.get(); }

  void Commit() {
    const herr_t flushed = H5Fflush(file_.get(), H5F_SCOPE_GLOBAL);
    std::string reason = flushed < 0 ? io::Hdf5Reason() : "";
    const herr_t closed = file_.Close();
    if (closed < 0 && reason.empty()) reason = io::Hdf5Reason();
    if (flushed < 0 || closed < 0) {
      throw IoError(output_ + ": cannot finish the HDF5 file " + tmp_ + ": " + reason);
    }
    io::RenameFile(tmp_, output_);
    committed_ = true;
  }

 private:
  std::string output_;
  std::string tmp_;
  io::Hdf5Handle file_;
  bool committed_ = false;
};

}  // namespace

bool FeatureMergeOptions::Check(std::string* error) const {
  auto fail = [&](const std::string& what) {
    if (error) *error = "Invalid FeatureMergeOptions::" + what;
    return false;
  };
  if (inputs.empty()) return fail("inputs: empty. Violated constraint: at least one input");
  if (output.empty()) return fail("output = ''. Violated constraint: non-empty");
  std::set<std::string> seen;
  for (const auto& in : inputs) {
    if (in.empty()) return fail("inputs: an empty path");
    if (!seen.insert(in).second) {
      return fail("inputs: '" + in + "' is given twice. Violated constraint: each input once");
    }
  }
  return true;
}

FeatureMergeSummary MergeFeatureFiles(const FeatureMergeOptions& options,
                                      const ProgressCallback& progress) {
  util::ThrowIfInvalid(options);
  const io::Hdf5ErrorsSilenced silenced;
  CheckOutputIsNoInput(options);
  std::vector<io::MergeInput> inputs;
  inputs.reserve(options.inputs.size());
  for (const auto& path : options.inputs) {
    // A shard still being written holds only the images up to its last checkpoint.
    if (const auto holder = io::OutputLock::Holder(path)) {
      throw IoError(path + " is being written by another process (" + *holder + ", lock file " +
                    io::OutputLock::PathFor(path) +
                    "); merge when that run (a shard still running?) has finished");
    }
    inputs.push_back(io::ReadMergeInput(path));
    if (progress) {
      const auto& in = inputs.back();
      progress(path + ": " + std::to_string(in.names.size()) + " image(s)" +
               (in.shard ? ", shard " + ToString(*in.shard) : ""));
    }
  }
  FeatureMergeSummary summary;
  summary.inputs = static_cast<int>(inputs.size());
  CheckSettings(inputs);
  CheckShards(inputs, options.allow_missing_shards, &summary);
  CheckNames(inputs);
  for (const auto& [key, value] : inputs[0].settings) {
    if (key != io::kShardSetting) summary.settings[key] = value;
  }

  io::CreateParentDirectories(options.output);
  const io::OutputLock lock(options.output);
  const fs::path parent = fs::path(options.output).parent_path();
  io::RemoveStaleTempFiles(
      parent.empty() ? "." : parent.string(), false, fs::path(options.output).filename().string());
  WorkingFile out(options.output);
  for (const auto& [key, value] : summary.settings) {
    io::WriteStringAttribute(out.get(), key, value, options.output);
  }
  io::WriteStringAttribute(
      out.get(), "ness_settings", io::JoinKeys(summary.settings), options.output);
  if (inputs[0].keypoint_convention) {
    io::WriteStringAttribute(
        out.get(), "keypoint_convention", *inputs[0].keypoint_convention, options.output);
  }
  const io::Hdf5Handle lcpl(H5Pcreate(H5P_LINK_CREATE));
  H5Pset_create_intermediate_group(lcpl.get(), 1);
  for (const auto& in : inputs) {
    const io::Hdf5Handle file(H5Fopen(in.path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
    if (!file.valid()) throw IoError(in.path + ": cannot open: " + io::Hdf5Reason());
    for (const auto& name : in.names) {
      if (H5Ocopy(file.get(), name.c_str(), out.get(), name.c_str(), H5P_DEFAULT, lcpl.get()) < 0) {
        throw IoError(in.path + ": cannot copy image '" + name + "' into " + options.output + ": " +
                      io::Hdf5Reason());
      }
      ++summary.images;
    }
  }
  out.Commit();
  return summary;
}

}  // namespace ness
