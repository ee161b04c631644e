// SPDX-License-Identifier: MIT
// `ness make-benchmark homography`: HPatches-layout sequences from a folder of photos, exact
// ground truth, deterministic by seed. Viewpoint sequences (v_<photo>): random homographies of
// growing strength (rotation, scale, perspective, shift). Illumination sequences (i_<photo>):
// a mild homography plus a strong photometric change (gamma, gain, colour cast, a smooth
// shading ramp, noise). Images 2..6 are rendered from the photo itself, so their borders hold
// real content wherever the photo extends beyond image 1.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace ness {

struct HomographyBenchmarkOptions {
  int width = 640;        // of every output image, px (>= 32)
  int height = 480;       // px (>= 32)
  int num_sequences = 0;  // 0 = one per photo; else the first n photos (sorted by name)
  // "alternate": photo k gives v_ when k is even, i_ when odd; "both": each photo gives both.
  std::string kinds = "alternate";
  uint32_t seed = 0;
  bool Check(std::string* error) const;
};

struct BenchmarkSummary {
  std::vector<std::string> sequences;  // folder names written
  int num_pairs = 0;
};

// Reads the photos (*.jpg, *.jpeg, *.png, *.ppm) of photo_dir, writes <out_dir>/<seq>/1.ppm ..
// 6.ppm, H_1_2 .. H_1_6, plus <out_dir>/pairs.csv (the authors' columns) and benchmark.json
// (options and photo list). Throws IoError for an unreadable photo or folder, InvalidArgument
// for bad options or an empty folder.
BenchmarkSummary MakeHomographyBenchmark(const std::string& photo_dir,
                                         const std::string& out_dir,
                                         const HomographyBenchmarkOptions& options);

}  // namespace ness
