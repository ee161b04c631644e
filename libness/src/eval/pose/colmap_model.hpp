// SPDX-License-Identifier: MIT
// Internal: readers of COLMAP's binary sparse model (images.bin, cameras.bin), as IMC-PT ships
// it under <scene>/dense/sparse/, for `ness make-lists imcpt --split test`.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "libness/src/eval/pose/calibration_io.hpp"

namespace ness::pose_internal {

struct ColmapImage {
  uint32_t id = 0;
  uint32_t camera_id = 0;
  double qvec[4] = {1, 0, 0, 0};  // w, x, y, z (world -> camera)
  double tvec[3] = {0, 0, 0};
  std::string name;
};

struct ColmapCamera {
  uint32_t id = 0;
  int model = 0;  // COLMAP model id: 0 SIMPLE_PINHOLE, 1 PINHOLE, ...
  uint64_t width = 0, height = 0;
  std::vector<double> params;
};

// By image / camera id. Throw IoError naming the file on a truncated or malformed file.
std::map<uint32_t, ColmapImage> ReadColmapImages(const std::string& path);
std::map<uint32_t, ColmapCamera> ReadColmapCameras(const std::string& path);

// World->camera R (COLMAP qvec2rotmat of the normalised quaternion), t and K (SIMPLE_PINHOLE or
// PINHOLE; other camera models throw IoError naming `what`).
Calibration ColmapCalibration(const ColmapImage& image,
                              const ColmapCamera& camera,
                              const std::string& what);

}  // namespace ness::pose_internal
