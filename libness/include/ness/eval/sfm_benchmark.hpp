// SPDX-License-Identifier: MIT
// Multi-view SfM benchmarks with exact poses (`ness make-benchmark sfm`): rooms of textured
// boxes on a textured floor in front of textured walls, every face a crop of a real photo, seen
// by 10-30 pinhole cameras on a path (an orbit, a sideways track with nearly collinear centres,
// or a zig-zag), with per-view exposure and colour changes and sensor noise. Rendered by ray
// casting with 2 x 2 supersampling and trilinear (mip-mapped) texture filtering, so the images
// are free of aliasing and consistent across views. Deterministic for a seed.
//
// Layout of one scene (COLMAP's text model conventions, docs/evaluation.md section 9):
//   <scene>/images/view_NNN.png
//   <scene>/sparse/cameras.txt   one PINHOLE camera (fx, fy, cx, cy in COLMAP's convention:
//                                the centre of the first pixel is (0.5, 0.5))
//   <scene>/sparse/images.txt    ground-truth world-to-camera poses (qw qx qy qz tx ty tz)
//   <scene>/sparse/points3D.txt  empty
// and <output>/benchmark.json with the options and the photos used.
#pragma once

#include <cstdint>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace ness {

struct SfmBenchmarkOptions {
  int num_scenes = 3;  // scenes scene_000 ... (>= 1); path kinds cycle orbit, track, zigzag
  int num_views = 16;  // cameras per scene, 3..200
  int width = 640;     // rendered image size, pixels (>= 64)
  int height = 480;
  double focal_px = 520;     // fx = fy, pixels; principal point at the image centre
  double noise_sigma = 2.0;  // Gaussian sensor noise, 8-bit levels (>= 0)
  // Per-view exposure gain drawn in [1 - lighting, 1 + lighting], with a colour cast and a
  // gamma change of the same relative size (0 = identical exposure in every view). In [0, 0.6].
  double lighting = 0.25;
  uint32_t seed = 1;

  bool Check(std::string* error) const;
};

// One camera of a scene: COLMAP conventions (x_cam = R X + t, pixel centres at k + 0.5).
struct SfmView {
  std::string name;  // image name relative to the scene's images/ folder
  cv::Matx33d R;
  cv::Vec3d t;
  cv::Mat image;  // CV_8UC3 (filled by RenderSfmScene)
};

struct SfmScene {
  std::string name;  // "scene_000"
  std::string path;  // "orbit", "track" or "zigzag"
  int width = 0, height = 0;
  double fx = 0, fy = 0, cx = 0, cy = 0;  // COLMAP PINHOLE parameters
  std::vector<SfmView> views;
};

// Renders scene number `index` (independent of the others: its generator is seeded with
// (seed, index)) from the photos (BGR, each >= 64 x 64; at least 3). Throws InvalidArgument.
SfmScene RenderSfmScene(const std::vector<cv::Mat>& photos,
                        const SfmBenchmarkOptions& options,
                        int index);

// Writes every scene into output_dir (layout above). Photos: the image files directly inside
// photos_dir, in name order. Returns the scene folder names. Throws IoError / InvalidArgument.
std::vector<std::string> MakeSfmBenchmark(const std::string& photos_dir,
                                          const std::string& output_dir,
                                          const SfmBenchmarkOptions& options);

}  // namespace ness
