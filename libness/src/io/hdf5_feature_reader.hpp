// SPDX-License-Identifier: MIT
// Reads an hloc-layout features file (ness/feature_io.hpp, hdf5): the image groups, and per
// image its `keypoints` N x 2 and `descriptors` D x N (any float or integer dtype, converted to
// float). Not thread-safe (libhdf5 is not): one thread reads. Internal to libness.
#pragma once

#include <hdf5.h>

#include <opencv2/core.hpp>
#include <set>
#include <string>

#include "libness/src/io/feature_source.hpp"
#include "libness/src/io/hdf5_handle.hpp"

namespace ness::io {

class Hdf5FeatureReader : public FeatureSource {
 public:
  // Opens `path` read-only and lists its images, after the listing and the lookup of every
  // image's datasets ran in a child process (CheckReadInChild). Throws IoError naming the file.
  explicit Hdf5FeatureReader(const std::string& path);

  const std::string& path() const override { return path_; }
  // "a/b.jpg" per image group.
  const std::set<std::string>& images() const override { return images_; }

  // The number of keypoints and the descriptor length D of `name` without reading them.
  // Throws IoError "<path>: image '<name>' has no descriptors ..." when it has none, and for
  // shapes other than keypoints N x 2 and descriptors D x N.
  void DescriptorShape(const std::string& name,
                       long long* num_keypoints,
                       long long* dim) const override;
  // The keypoints and descriptors of `name`. Throws IoError as DescriptorShape, or when a read
  // fails.
  StoredFeatures Read(const std::string& name) const override;

 private:
  std::string path_;
  Hdf5Handle file_;
  std::set<std::string> images_;
};

}  // namespace ness::io
