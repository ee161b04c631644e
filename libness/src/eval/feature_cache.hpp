// SPDX-License-Identifier: MIT
// An HDF5 feature cache for long evaluations (internal): one file per method, one group per
// image (key = image path) holding points (N x 2 float), scores (N) and descriptors (N x D
// float), with the method signature as a root attribute. Written after every image, so that an
// interrupted run resumes. Not thread-safe: one thread uses a cache at a time.
#pragma once

#include <string>

#include "ness/eval/eval_features.hpp"

namespace ness::eval {

// The signature of features made with `options` (detector, top-k, descriptor, patch size,
// model, the detector's effective settings): a cache holds features of one signature. Shared by
// `ness eval homography` and `pose`.
std::string FeatureSignature(const FeatureOptions& options);

class FeatureCache {
 public:
  // Opens or creates `path`. Throws IoError when the file exists with another signature (a
  // different method or parameters) or is not a readable HDF5 file.
  FeatureCache(const std::string& path, const std::string& signature);
  ~FeatureCache();
  FeatureCache(const FeatureCache&) = delete;
  FeatureCache& operator=(const FeatureCache&) = delete;

  // True and fills *features when `key` is stored.
  bool Load(const std::string& key, Features* features);
  void Store(const std::string& key, const Features& features);

 private:
  std::string path_;
  long long file_ = -1;  // hid_t
};

}  // namespace ness::eval
