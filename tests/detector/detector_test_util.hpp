// SPDX-License-Identifier: MIT
// Helpers shared by the detector tests: the shared runtime, random images and map comparison.
#pragma once

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <opencv2/core.hpp>
#include <random>
#include <string>

#include "host/runtime.hpp"
#include "tests/reference/detector_reference.hpp"

namespace ness::test {

inline std::shared_ptr<host::Runtime> DetectorRuntime() {
  static std::shared_ptr<host::Runtime> rt = host::Runtime::Create(DeviceOptions{}, "");
  return rt;
}

// Uniform random pixels of the given type, smoothed a little when `smooth` (so that images have
// structure at several scales, not only noise).
inline cv::Mat RandomImage(int width, int height, int type, std::mt19937& rng) {
  cv::Mat m(height, width, type);
  const int depth = CV_MAT_DEPTH(type);
  const int n = static_cast<int>(m.total() * m.channels());
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int i = 0; i < n; ++i) {
    const double v = u(rng);
    if (depth == CV_8U) m.data[i] = static_cast<uint8_t>(v * 255.999);
    if (depth == CV_16U)
      reinterpret_cast<uint16_t*>(m.data)[i] = static_cast<uint16_t>(v * 65535.999);
    if (depth == CV_32F) reinterpret_cast<float*>(m.data)[i] = static_cast<float>(v);
  }
  return m;
}

// max |a - b| over the image, and the largest |b|.
struct MapDiff {
  double max_abs = 0;
  double max_ref = 0;
  double rel_l2 = 0;  // ||a - b|| / ||b||
};
inline MapDiff Compare(const cv::Mat& device, const reference::Map& ref) {
  MapDiff d;
  double num = 0, den = 0;
  for (int y = 0; y < ref.height; ++y)
    for (int x = 0; x < ref.width; ++x) {
      const double a = device.at<float>(y, x);
      const double b = ref.at(x, y);
      d.max_abs = std::max(d.max_abs, std::abs(a - b));
      d.max_ref = std::max(d.max_ref, std::abs(b));
      num += (a - b) * (a - b);
      den += b * b;
    }
  d.rel_l2 = den > 0 ? std::sqrt(num / den) : std::sqrt(num);
  return d;
}

inline std::string SizeName(int w, int h) { return std::to_string(w) + "x" + std::to_string(h); }

}  // namespace ness::test
