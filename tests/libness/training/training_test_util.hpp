// SPDX-License-Identifier: MIT
// Helpers for the training tests: small synthetic photos written to a scratch folder (smooth
// gradients plus random rectangles, so crops differ), a fixture holding such a folder, a
// corrupt "image" and small TrainingOptions.
#pragma once

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <string>
#include <vector>

#include "ness/training.hpp"

#include "tests/test_util.hpp"

namespace ness::test {

inline std::string WriteSyntheticImage(const std::filesystem::path& path,
                                       int width,
                                       int height,
                                       uint32_t seed) {
  std::mt19937 rng(seed);
  cv::Mat img(height, width, CV_8UC3);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      img.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<uint8_t>((x * 255) / std::max(1, width)),
                                          static_cast<uint8_t>((y * 255) / std::max(1, height)),
                                          static_cast<uint8_t>(rng() % 256));
    }
  }
  for (int r = 0; r < 6; ++r) {
    cv::Point a(rng() % width, rng() % height), b(rng() % width, rng() % height);
    cv::rectangle(img, a, b, cv::Scalar(rng() % 256, rng() % 256, rng() % 256), cv::FILLED);
  }
  cv::imwrite(path.string(), img);
  return path.string();
}

// `count` PNG images of assorted sizes (all >= min_side) in dir; returns their paths.
inline std::vector<std::string> WriteSyntheticImages(const std::filesystem::path& dir,
                                                     int count,
                                                     int min_side) {
  std::vector<std::string> paths;
  for (int i = 0; i < count; ++i) {
    const int w = min_side + (i * 37) % 50, h = min_side + (i * 23) % 40;
    paths.push_back(WriteSyntheticImage(dir / ("img" + std::to_string(i) + ".png"), w, h, 100 + i));
  }
  return paths;
}

// `count` synthetic images (sides >= min_side) in the test's scratch folder.
inline std::vector<std::string> ScratchSyntheticImages(int count, int min_side) {
  return WriteSyntheticImages(ScratchDir(), count, min_side);
}

inline std::string WriteCorruptImage(const std::filesystem::path& path) {
  std::ofstream out(path, std::ios::binary);
  out << "this is not a JPEG file at all";
  return path.string();
}

// A fixture with kCount synthetic images (sides >= kMinSide) in dir_ / "img", paths images_.
template <int kCount, int kMinSide>
class SyntheticImagesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = ScratchDir();
    std::filesystem::create_directories(dir_ / "img");
    images_ = WriteSyntheticImages(dir_ / "img", kCount, kMinSide);
  }
  std::filesystem::path dir_;
  std::vector<std::string> images_;
};

// Training options for unit tests: no lists or output folder, 96 px crops, batches of 2.
inline TrainingOptions SmallTrainingOptions(int num_keypoints, int num_homographies) {
  TrainingOptions o;
  o.train_list = "unused";
  o.output_dir = "unused";
  o.crop_size = 96;
  o.batch_size = 2;
  o.num_keypoints = num_keypoints;
  o.num_homographies = num_homographies;
  return o;
}

}  // namespace ness::test
