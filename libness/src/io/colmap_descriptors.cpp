// SPDX-License-Identifier: MIT
// ColmapDescriptorBytes (colmap_descriptors.hpp).
#include "libness/src/io/colmap_descriptors.hpp"

#include <algorithm>
#include <cmath>

#include "ness/error.hpp"

namespace ness::io {

std::vector<uint8_t> ColmapDescriptorBytes(const ImageFeatures& f) {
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
  std::vector<uint8_t> bytes(static_cast<size_t>(n) * 128);
  for (int i = 0; i < n; ++i) {
    const float* d = f.descriptors.ptr<float>(i);
    for (int j = 0; j < 128; ++j) {
      const float v = std::round(d[j] * scale);
      bytes[static_cast<size_t>(i) * 128 + j] =
          std::isfinite(v) ? static_cast<uint8_t>(std::min(255.0f, std::max(0.0f, v))) : 0;
    }
  }
  return bytes;
}

}  // namespace ness::io
