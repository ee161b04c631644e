// SPDX-License-Identifier: MIT
// Per-image-file writers: COLMAP feature-import text ("<dir>/<name>.txt") and NumPy
// ("<dir>/<name>.npz"). Each file is written atomically, so an interrupted run leaves only
// complete files behind.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <set>
#include <string>
#include <system_error>

#include "ness/error.hpp"

#include "libness/src/io/atomic_file.hpp"
#include "libness/src/io/feature_arrays.hpp"
#include "libness/src/io/writers.hpp"

namespace ness::io {

namespace {

namespace fs = std::filesystem;

class PerImageWriter : public FeatureWriter {
 public:
  PerImageWriter(const FeatureWriterOptions& options, std::string suffix)
      : options_(options), suffix_(std::move(suffix)) {
    std::error_code ec;
    if (fs::exists(options_.output, ec) && !fs::is_directory(options_.output, ec)) {
      throw IoError(options_.output + ": exists and is not a directory (--format " +
                    ToString(options_.format) + " writes one file per image into a directory)");
    }
    fs::create_directories(options_.output, ec);
    if (ec) throw IoError(options_.output + ": cannot create directory: " + ec.message());
  }

  bool Contains(const std::string& name) const override {
    if (written_.count(name)) return true;
    std::error_code ec;
    return options_.resume && fs::is_regular_file(PathFor(name), ec);
  }

  std::string PathFor(const std::string& name) const override {
    return (fs::path(options_.output) / (name + suffix_)).string();
  }

  std::vector<PlannedFile> PlannedFiles(const std::vector<std::string>& names) const override {
    std::vector<PlannedFile> files;
    files.reserve(names.size());
    for (const auto& name : names) {
      files.push_back({PathFor(name), options_.output, "the features of '" + name + "'"});
    }
    return files;
  }

  void Write(const ImageFeatures& features) override {
    CheckImageName(features.name);
    WriteFileAtomic(PathFor(features.name), Encode(features));
    written_.insert(features.name);
  }

  void Commit() override {}

 protected:
  virtual std::vector<uint8_t> Encode(const ImageFeatures& features) const = 0;
  FeatureWriterOptions options_;

 private:
  std::string suffix_;
  std::set<std::string> written_;
};

class NpzWriter : public PerImageWriter {
 public:
  explicit NpzWriter(const FeatureWriterOptions& options) : PerImageWriter(options, ".npz") {}

 private:
  std::vector<uint8_t> Encode(const ImageFeatures& features) const override {
    return EncodeNpz(FeatureArrays(features));
  }
};

class ColmapWriter : public PerImageWriter {
 public:
  explicit ColmapWriter(const FeatureWriterOptions& options) : PerImageWriter(options, ".txt") {}

 private:
  std::vector<uint8_t> Encode(const ImageFeatures& f) const override {
    const int n = static_cast<int>(f.keypoints.size());
    if (f.descriptors.empty() || f.descriptors.cols != 128 || f.descriptors.rows != n ||
        f.descriptors.type() != CV_32FC1) {
      throw InvalidArgument("image '" + f.name +
                            "': the COLMAP format needs N x 128 float descriptors (use "
                            "--descriptor sift or rootsift)");
    }
    float scale;
    if (f.descriptor_kind == "sift") {
      scale = 1.0f;  // OpenCV SIFT already holds integers in [0, 255]
    } else if (f.descriptor_kind == "rootsift") {
      scale = 512.0f;  // COLMAP's FeatureDescriptorsToUnsignedByte factor
    } else {
      throw InvalidArgument("image '" + f.name + "': no uint8 conversion for descriptor kind '" +
                            f.descriptor_kind + "' (COLMAP format supports sift, rootsift)");
    }
    std::string out = std::to_string(n) + " 128\n";
    char buf[64];
    for (int i = 0; i < n; ++i) {
      const Keypoint& k = f.keypoints[static_cast<size_t>(i)];
      std::snprintf(buf, sizeof(buf), "%.9g %.9g %.9g 0", k.x, k.y, f.keypoint_scale);
      out += buf;
      const float* d = f.descriptors.ptr<float>(i);
      for (int j = 0; j < 128; ++j) {
        const float v = std::round(d[j] * scale);
        const int u = std::isfinite(v) ? static_cast<int>(std::min(255.0f, std::max(0.0f, v))) : 0;
        out += ' ';
        out += std::to_string(u);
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
