// SPDX-License-Identifier: MIT
// COLMAP's uint8 SIFT descriptors from ness's float ones, shared by the colmap (text) and
// colmap-db writers. Internal to libness.
#pragma once

#include <cstdint>
#include <vector>

#include "ness/feature_io.hpp"

namespace ness::io {

// N x 128 uint8, row-major, row i describing features.keypoints[i]: "sift" values (OpenCV SIFT,
// integers in [0, 255]) rounded, "rootsift" values scaled by 512 (COLMAP's factor for its own
// unit-norm descriptors), rounded and clamped to [0, 255]; a non-finite value becomes 0.
// Throws InvalidArgument naming the image unless the descriptors are N x 128 CV_32F of kind
// sift or rootsift.
std::vector<uint8_t> ColmapDescriptorBytes(const ImageFeatures& features);

}  // namespace ness::io
