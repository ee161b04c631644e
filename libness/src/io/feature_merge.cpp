// SPDX-License-Identifier: MIT
// MergeFeatureFiles (ness/feature_merge.hpp): every input read and checked (settings, shards,
// image names) before anything is written, then the image groups copied with H5Ocopy into a
// working file "<output>.tmp.*" that is renamed over the output at the end.
#include "ness/feature_merge.hpp"

#include <hdf5.h>
#include <sys/stat.h>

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
#include "libness/src/io/merge_checks.hpp"
#include "libness/src/io/merge_input.hpp"
#include "libness/src/io/output_lock.hpp"
#include "libness/src/io/output_settings.hpp"

namespace ness {

namespace {

namespace fs = std::filesystem;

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
  io::CheckSettings(inputs);
  io::CheckShards(
      inputs, options.allow_missing_shards, &summary.shard_count, &summary.missing_shards);
  io::CheckNames(inputs);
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
