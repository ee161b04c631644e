// SPDX-License-Identifier: MIT
// Descriptor matching for evaluation (docs/evaluation.md section 2): exact L2 nearest neighbours
// in both directions, the mutual check, and the Lowe ratio test applied in both directions.
// Deterministic and threaded; distances are true (not squared) Euclidean distances.
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace ness {

struct MatchOptions {
  // Lowe ratio r: a mutual pair (i, j) is kept iff d1(i) < r * d2(i) over image 2 AND
  // d1'(j) < r * d2'(j) over image 1 (strict; d1/d2 = nearest/second-nearest L2 distance).
  // r = 1 keeps every mutual pair except exact distance ties (the authors' classical setting).
  // Must be > 0 and finite. When a side has a single descriptor, its second distance is +inf
  // and that side's ratio test passes.
  double ratio = 1.0;
  // false: skip the ratio test (mutual nearest neighbour only; the authors' `lowe_ratio: null`).
  bool use_ratio = true;
  // false: keep every nearest neighbour 1 -> 2 that passes its own ratio test, no mutual check.
  bool mutual = true;
  // Worker threads for the searches; 0 = std::thread::hardware_concurrency(). The result does
  // not depend on this value.
  int num_threads = 0;

  // Returns false and fills *error ("Invalid MatchOptions::ratio = 0. Violated constraint:
  // ratio > 0 and finite") when an option is invalid.
  bool Check(std::string* error) const;
};

// A correspondence from descriptor row index1 of image 1 to row index2 of image 2.
struct Match {
  int index1 = 0;
  int index2 = 0;
  float distance = 0;  // L2 distance between the two descriptors (not squared)
};

// The nearest and second-nearest neighbours of every query row among the reference rows.
// Ties in distance go to the lower reference index. second = -1 when only one reference exists.
struct NeighborPairs {
  std::vector<int> first;
  std::vector<int> second;
  std::vector<float> first_distance;   // L2, not squared
  std::vector<float> second_distance;  // L2; +inf when second = -1
};

// Exact two-nearest-neighbour search (FLANN linear index, L2). query and reference: CV_32F,
// one descriptor per row, same number of columns, reference with >= 1 row.
// Throws InvalidArgument on wrong types or shapes.
NeighborPairs FindTwoNearest(const cv::Mat& query, const cv::Mat& reference, int num_threads = 0);

// Matches descriptors1 (N1 x D, CV_32F) against descriptors2 (N2 x D, CV_32F). Returns the
// matches sorted by index1 (each index1 and, with `mutual`, each index2 at most once).
// Empty inputs give no matches. Throws InvalidArgument on bad options, types or shapes.
std::vector<Match> MatchDescriptors(const cv::Mat& descriptors1,
                                    const cv::Mat& descriptors2,
                                    const MatchOptions& options = {});

// The matching rule applied to precomputed searches: nn12 = FindTwoNearest(d1, d2) and
// nn21 = FindTwoNearest(d2, d1). Lets a caller sweep the ratio without searching again
// (tuning). Same result as MatchDescriptors with the same options.
std::vector<Match> MatchFromNeighbors(const NeighborPairs& nn12,
                                      const NeighborPairs& nn21,
                                      const MatchOptions& options);

}  // namespace ness
