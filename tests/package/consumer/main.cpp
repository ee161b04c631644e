// SPDX-License-Identifier: MIT
// A downstream project of an installed ness: find_package(Ness), link Ness::ness, detect.
#include <cstdio>
#include <opencv2/imgproc.hpp>

#include "ness/detector.hpp"
int main() {
  auto d = ness::Detector::Create({});
  cv::Mat img(64, 64, CV_8UC1, cv::Scalar(0));
  cv::rectangle(img, {20, 20}, {40, 40}, cv::Scalar(255), -1);
  const size_t n = d->Detect(img).keypoints.size();
  std::printf("%zu keypoints on %s\n", n, d->device().name.c_str());
  return n == 4 ? 0 : 1;  // the four corners of the square
}
