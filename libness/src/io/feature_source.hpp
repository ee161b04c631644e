// SPDX-License-Identifier: MIT
// Where ness::MatchFeatures reads features from: an hloc HDF5 file (Hdf5FeatureReader) or a
// COLMAP database (match/colmap_db_matches.hpp). Not thread-safe: one thread reads. Internal.
#pragma once

#include <opencv2/core.hpp>
#include <set>
#include <string>

namespace ness::io {

struct StoredFeatures {
  // N x 2 CV_32F (x, y) in the source's convention: hloc's for HDF5 (pixel centres at integer
  // coordinates), COLMAP's for a database (the first pixel centre at 0.5, 0.5).
  cv::Mat keypoints;
  cv::Mat descriptors;  // N x D CV_32F
};

class FeatureSource {
 public:
  virtual ~FeatureSource() = default;
  // The file, for messages.
  virtual const std::string& path() const = 0;
  // The images that have features.
  virtual const std::set<std::string>& images() const = 0;
  // The number of keypoints and the descriptor length D of `name` without reading them.
  // Throws IoError naming the file when the image has no descriptors or bad shapes.
  virtual void DescriptorShape(const std::string& name,
                               long long* num_keypoints,
                               long long* dim) const = 0;
  // The keypoints and descriptors of `name`. Throws IoError as DescriptorShape, or when a read
  // fails.
  virtual StoredFeatures Read(const std::string& name) const = 0;
};

}  // namespace ness::io
