// SPDX-License-Identifier: MIT
// Naive double-precision reference for mutual nearest-neighbour matching with the two-sided
// Lowe ratio (docs/evaluation.md section 2): full distance matrix, top-2 along rows and columns.
#pragma once

#include <cmath>
#include <limits>
#include <opencv2/core.hpp>
#include <vector>

namespace ness::reference {

struct RefMatch {
  int index1;
  int index2;
  double distance;
};

inline std::vector<RefMatch> MatchMutualRatio(const cv::Mat& d1,
                                              const cv::Mat& d2,
                                              double ratio,
                                              bool use_ratio) {
  const int n1 = d1.rows, n2 = d2.rows;
  std::vector<double> dist(static_cast<size_t>(n1) * n2);
  for (int i = 0; i < n1; ++i) {
    for (int j = 0; j < n2; ++j) {
      double s = 0;
      for (int c = 0; c < d1.cols; ++c) {
        const double e = static_cast<double>(d1.at<float>(i, c)) - d2.at<float>(j, c);
        s += e * e;
      }
      dist[static_cast<size_t>(i) * n2 + j] = std::sqrt(s);
    }
  }
  const double inf = std::numeric_limits<double>::infinity();
  // Top-2 of each row (over j) and each column (over i); ties keep the lower index first.
  std::vector<int> nn12(n1, -1), nn21(n2, -1);
  std::vector<double> b12(n1, inf), s12(n1, inf), b21(n2, inf), s21(n2, inf);
  for (int i = 0; i < n1; ++i) {
    for (int j = 0; j < n2; ++j) {
      const double d = dist[static_cast<size_t>(i) * n2 + j];
      if (d < b12[i]) {
        s12[i] = b12[i];
        b12[i] = d;
        nn12[i] = j;
      } else if (d < s12[i]) {
        s12[i] = d;
      }
      if (d < b21[j]) {
        s21[j] = b21[j];
        b21[j] = d;
        nn21[j] = i;
      } else if (d < s21[j]) {
        s21[j] = d;
      }
    }
  }
  std::vector<RefMatch> out;
  for (int i = 0; i < n1; ++i) {
    const int j = nn12[i];
    if (j < 0 || nn21[j] != i) continue;
    if (use_ratio) {
      if (!(s12[i] == inf || b12[i] / s12[i] < ratio)) continue;
      if (!(s21[j] == inf || b21[j] / s21[j] < ratio)) continue;
    }
    out.push_back({i, j, b12[i]});
  }
  return out;
}

}  // namespace ness::reference
