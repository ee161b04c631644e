// SPDX-License-Identifier: MIT
// Per-image arrays (hloc layout) and image-name validation.
#include "libness/src/io/feature_arrays.hpp"

#include <sstream>

#include "ness/error.hpp"

namespace ness::io {

void CheckImageName(const std::string& name) {
  auto bad = [&](const std::string& why) {
    throw InvalidArgument("invalid image name '" + name + "': " + why);
  };
  if (name.empty()) bad("empty");
  if (name.front() == '/') bad("absolute path; names are relative to the root");
  for (unsigned char c : name) {
    if (c < 0x20 || c == 0x7f) bad("control character");
    if (c == '\\') bad("backslash; use '/'");
  }
  std::stringstream parts(name);
  std::string part;
  while (std::getline(parts, part, '/')) {
    if (part.empty() || part == "." || part == "..") bad("empty, '.' or '..' component");
  }
  if (name.back() == '/') bad("ends with '/'");
}

std::vector<NpyArray> FeatureArrays(const ImageFeatures& f, bool as_half) {
  const auto values = as_half ? MakeHalfArray : MakeFloatArray;
  const size_t n = f.keypoints.size();
  std::vector<float> xy(2 * n), scores(n), base(n), stability(n);
  for (size_t i = 0; i < n; ++i) {
    xy[2 * i] = f.keypoints[i].x - 0.5f;
    xy[2 * i + 1] = f.keypoints[i].y - 0.5f;
    scores[i] = f.keypoints[i].score;
    base[i] = f.keypoints[i].base_score;
    stability[i] = f.keypoints[i].stability;
  }
  std::vector<NpyArray> arrays;
  arrays.push_back(MakeFloatArray("keypoints", {n, 2}, xy));
  arrays.back().attributes["uncertainty"] = 1.0;
  arrays.push_back(values("scores", {n}, scores));
  arrays.push_back(values("base_scores", {n}, base));
  if (!f.descriptors.empty()) {
    if (f.descriptors.type() != CV_32FC1 || static_cast<size_t>(f.descriptors.rows) != n) {
      throw InvalidArgument("image '" + f.name + "': descriptors must be N x D CV_32F with N = " +
                            std::to_string(n) + " rows, got " + std::to_string(f.descriptors.rows) +
                            " x " + std::to_string(f.descriptors.cols));
    }
    const auto d = static_cast<size_t>(f.descriptors.cols);
    std::vector<float> dn(d * n);  // transposed: D x N, as hloc stores them
    for (size_t i = 0; i < n; ++i) {
      const float* row = f.descriptors.ptr<float>(static_cast<int>(i));
      for (size_t k = 0; k < d; ++k) dn[k * n + i] = row[k];
    }
    arrays.push_back(values("descriptors", {d, n}, dn));
  }
  if (f.has_stability) arrays.push_back(values("stability", {n}, stability));
  arrays.push_back(MakeInt64Array("image_size", {2}, {f.width, f.height}));
  return arrays;
}

}  // namespace ness::io
