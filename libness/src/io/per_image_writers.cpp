// SPDX-License-Identifier: MIT
// Per-image-file writers: COLMAP feature-import text ("<dir>/<name>.txt") and NumPy
// ("<dir>/<name>.npz"). Each file is written atomically, so an interrupted run leaves only
// complete files behind; "<dir>/ness_settings.json" records the settings (checked by
// --resume), "<dir>.lock" ("<dir>.<K>-of-<N>.lock" for a shard) keeps a second writer out, and
// temporary files of ended runs are removed.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <system_error>
#include <utility>
#include <vector>

#include "ness/error.hpp"

#include "base/io/atomic_file.hpp"
#include "libness/src/io/colmap_descriptors.hpp"
#include "libness/src/io/feature_arrays.hpp"
#include "libness/src/io/npz.hpp"
#include "libness/src/io/output_lock.hpp"
#include "libness/src/io/output_settings.hpp"
#include "libness/src/io/writers.hpp"

namespace ness::io {

namespace {

namespace fs = std::filesystem;

class PerImageWriter : public FeatureWriter {
 public:
  PerImageWriter(const FeatureWriterOptions& options, std::string suffix)
      : options_(options), suffix_(std::move(suffix)) {
    const std::string& out = options_.output;
    std::error_code ec;
    if (fs::exists(out, ec) && !fs::is_directory(out, ec)) {
      throw IoError(out + ": exists and is not a directory (--format " + ToString(options_.format) +
                    " writes one file per image into a directory)");
    }
    // One lock per shard: the shards of a folder write disjoint files side by side.
    const ShardSpec& shard = options_.shard;
    lock_ = std::make_unique<OutputLock>(
        out,
        shard.sharded() ? "." + std::to_string(shard.index) + "-of-" + std::to_string(shard.count)
                        : "");
    // A shard removes only the temporary files of its own images: the folder's other shards may
    // run on other machines, whose PIDs mean nothing here (docs/extraction.md, Sharding).
    std::function<bool(const std::string&)> owned;
    if (shard.sharded()) {
      owned = [this, shard](const std::string& relative) {
        const bool feature_file =
            relative.size() > suffix_.size() &&
            relative.compare(relative.size() - suffix_.size(), suffix_.size(), suffix_) == 0;
        const std::string name =
            feature_file ? relative.substr(0, relative.size() - suffix_.size()) : relative;
        return ShardOf(name, shard.count) == shard.index;
      };
    }
    stale_ = RemoveStaleTempFiles(out, true, "", owned);
    // The settings the folder's files were made with: with --resume they must be this run's;
    // without it, files of other settings would stay beside the new ones, so that is refused
    // too (the folder is never emptied by us).
    const std::optional<Settings> recorded = ReadSettingsFile(SettingsFilePath(out));
    if (recorded) {
      std::vector<std::string> keys;
      std::map<std::string, std::optional<std::string>> values;
      for (const auto& [key, value] : *recorded) {
        keys.push_back(key);
        values[key] = value;
      }
      for (const auto& [key, value] : options_.attributes) {
        (void)value;
        keys.push_back(key);
      }
      const std::string mismatch = CompareSettings(out, keys, values, options_.attributes, true);
      if (!mismatch.empty()) {
        if (options_.resume) throw InvalidArgument(mismatch);
        throw InvalidArgument(
            mismatch.substr(0, mismatch.rfind("; resume only")) +
            "; its feature files would mix two settings: remove the folder or choose another "
            "output");
      }
      settings_written_ = true;
    } else if (options_.resume && HoldsFeatureFiles()) {
      throw InvalidArgument(out + " records no settings (" + SettingsFilePath(out) +
                            " is missing: made by an older ness extract?), so --resume cannot "
                            "check that its files match this run; choose another output");
    }
  }

  bool Contains(const std::string& name) const override {
    if (written_.count(name)) return true;
    std::error_code ec;
    return options_.resume && fs::is_regular_file(PathFor(name), ec);
  }

  std::string PathFor(const std::string& name) const override {
    return (fs::path(options_.output) / (name + suffix_)).string();
  }

  std::vector<std::string> stale_files_removed() const override { return stale_; }

  std::vector<PlannedFile> PlannedFiles(const std::vector<std::string>& names) const override {
    std::vector<PlannedFile> files;
    files.reserve(names.size() + 1);
    files.push_back({SettingsFilePath(options_.output), options_.output, "the settings file"});
    for (const auto& name : names) {
      files.push_back({PathFor(name), options_.output, "the features of '" + name + "'"});
    }
    return files;
  }

  void Write(const ImageFeatures& features) override {
    CheckImageName(features.name);
    const std::vector<uint8_t> bytes = Encode(features);
    if (!settings_written_) {
      // Before the first feature file, so that no file of this run is ever unaccounted for.
      WriteSettingsFile(SettingsFilePath(options_.output), options_.attributes);
      settings_written_ = true;
    }
    WriteFileAtomic(PathFor(features.name), bytes);
    written_.insert(features.name);
  }

  void Commit() override {}

 protected:
  virtual std::vector<uint8_t> Encode(const ImageFeatures& features) const = 0;
  FeatureWriterOptions options_;

 private:
  bool HoldsFeatureFiles() const {
    std::error_code ec;
    fs::recursive_directory_iterator it(options_.output, ec);
    for (; !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) {
      const std::string name = it->path().filename().string();
      if (name.size() > suffix_.size() &&
          name.compare(name.size() - suffix_.size(), suffix_.size(), suffix_) == 0) {
        return true;
      }
    }
    return false;
  }

  std::string suffix_;
  std::unique_ptr<OutputLock> lock_;
  std::vector<std::string> stale_;
  bool settings_written_ = false;
  std::set<std::string> written_;
};

class NpzWriter : public PerImageWriter {
 public:
  explicit NpzWriter(const FeatureWriterOptions& options) : PerImageWriter(options, ".npz") {}

 private:
  std::vector<uint8_t> Encode(const ImageFeatures& features) const override {
    return EncodeNpz(FeatureArrays(features, options_.as_half));
  }
};

class ColmapWriter : public PerImageWriter {
 public:
  explicit ColmapWriter(const FeatureWriterOptions& options) : PerImageWriter(options, ".txt") {}

 private:
  std::vector<uint8_t> Encode(const ImageFeatures& f) const override {
    const std::vector<uint8_t> descriptors = ColmapDescriptorBytes(f);
    const int n = static_cast<int>(f.keypoints.size());
    std::string out = std::to_string(n) + " 128\n";
    char buf[64];
    for (int i = 0; i < n; ++i) {
      const Keypoint& k = f.keypoints[static_cast<size_t>(i)];
      std::snprintf(buf, sizeof(buf), "%.9g %.9g %.9g 0", k.x, k.y, f.keypoint_scale);
      out += buf;
      for (int j = 0; j < 128; ++j) {
        out += ' ';
        out += std::to_string(descriptors[static_cast<size_t>(i) * 128 + j]);
      }
      out += '\n';
    }
    return std::vector<uint8_t>(out.begin(), out.end());
  }
};

}  // namespace

std::unique_ptr<FeatureWriter> CreateColmapWriter(const FeatureWriterOptions& options) {
  return std::make_unique<ColmapWriter>(options);
}

std::unique_ptr<FeatureWriter> CreateNpzWriter(const FeatureWriterOptions& options) {
  return std::make_unique<NpzWriter>(options);
}

}  // namespace ness::io
