// SPDX-License-Identifier: MIT
// Synthetic two-view pose benchmarks with exact ground truth (`ness make-benchmark pose`):
// piecewise-planar scenes (three planes at different depths and orientations, so that F is not
// degenerate), each textured with a real photo, rendered from two known pinhole cameras by
// cv::warpPerspective per plane with a per-pixel depth test. Deterministic for a seed.
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "ness/eval/pose_pairs.hpp"

namespace ness {

struct PoseBenchmarkOptions {
  int num_pairs = 40;
  int width = 640;  // rendered image size, pixels
  int height = 480;
  double focal_px = 520;        // fx = fy; principal point at the image centre (OpenCV convention)
  double min_rotation_deg = 4;  // relative rotation angle drawn uniformly in [min, max]
  double max_rotation_deg = 20;
  double noise_sigma = 2.0;  // Gaussian pixel noise (8-bit levels) added to every render
  unsigned seed = 1;

  bool Check(std::string* error) const;
};

struct RenderedPair {
  cv::Mat image0, image1;  // CV_8UC3
  PosePair pair;           // K0, K1, T_0to1 (x1 = R x0 + t); image names left empty
};

// Renders pair number `index` of the benchmark defined by options (independent of the other
// pairs: the generator is seeded with (seed, index)) from three of the photos (BGR images,
// each >= 64 x 64). Throws InvalidArgument on invalid options or fewer than 3 photos.
RenderedPair RenderPosePair(const std::vector<cv::Mat>& photos,
                            const PoseBenchmarkOptions& options,
                            int index);

// Writes the benchmark into output_dir: images/<i>_0.png, images/<i>_1.png and pairs.txt (the
// pairs text format, paths relative to output_dir). Photos are every image file under
// photos_dir (recursively; one per top-level subfolder, the first in name order). Returns the
// number of pairs written. Throws IoError / InvalidArgument.
int MakePoseBenchmark(const std::string& photos_dir,
                      const std::string& output_dir,
                      const PoseBenchmarkOptions& options);

}  // namespace ness
