// SPDX-License-Identifier: MIT
// What the tests of the extraction pipeline share (tests/extract/extraction_test.cpp,
// extraction_workers_test.cpp): a simple deterministic detector (the brightest pixels), an
// in-memory writer and a collection of small random images with one bad file.
#pragma once

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "ness/extraction.hpp"

#include "tests/test_util.hpp"

namespace ness::test {

// Keypoints = the 10 brightest pixels (raster order on ties), score = grey value.
inline Detection BrightestPixels(const cv::Mat& image, bool keep_maps) {
  cv::Mat grey;
  if (image.channels() == 3) {
    cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  } else {
    grey = image;
  }
  cv::Mat f;
  grey.convertTo(f, CV_32F);
  std::vector<std::pair<float, int>> all;
  for (int i = 0; i < static_cast<int>(f.total()); ++i)
    all.push_back({-f.at<float>(i / f.cols, i % f.cols), i});
  std::sort(all.begin(), all.end());
  Detection d;
  d.width = image.cols;
  d.height = image.rows;
  for (size_t i = 0; i < std::min<size_t>(10, all.size()); ++i) {
    Keypoint k;
    k.x = static_cast<float>(all[i].second % f.cols) + 0.5f;
    k.y = static_cast<float>(all[i].second / f.cols) + 0.5f;
    k.score = k.base_score = -all[i].first;
    d.keypoints.push_back(k);
  }
  if (keep_maps) d.score_map = f;
  return d;
}

class MemoryWriter : public FeatureWriter {
 public:
  std::set<std::string> existing;
  std::vector<ImageFeatures> written;
  bool Contains(const std::string& name) const override { return existing.count(name) > 0; }
  void Write(const ImageFeatures& f) override { written.push_back(f); }
  void Commit() override {}
  std::string PathFor(const std::string& name) const override { return name; }
};

inline std::vector<ImageEntry> MakeCollection(const std::filesystem::path& dir, int n) {
  cv::RNG rng(TestSeed());
  for (int i = 0; i < n; ++i) {
    cv::Mat m(20 + i, 30 + 2 * i, CV_8UC3);
    rng.fill(m, cv::RNG::UNIFORM, 0, 256);
    char name[32];
    std::snprintf(name, sizeof(name), "img_%02d.png", i);
    cv::imwrite((dir / name).string(), m);
  }
  std::ofstream(dir / "img_50_bad.png") << "not an image";
  return EnumerateImages({dir.string()});
}

}  // namespace ness::test
