// SPDX-License-Identifier: MIT
// Matching the features of an hloc-layout HDF5 file (`ness extract --format hdf5`) for a list of
// image pairs, written in hloc's matches layout, or those of a COLMAP database (`ness extract
// --format colmap-db`), written into its matches tables (docs/matching.md): the pair list (a pairs
// text file, all pairs, or each image with the next N), descriptor matching with
// ness::MatchDescriptors (mutual nearest neighbours, two-sided Lowe ratio), optional geometric
// verification (OpenCV USAC), on worker threads, resumable, the output written through a working
// file.
#pragma once

#include <atomic>
#include <functional>
#include <string>
#include <vector>

#include "ness/matching.hpp"

namespace ness {

// One pair to match: image names as in the features file.
struct ImagePair {
  std::string name0;
  std::string name1;
  // Where the pair came from, for messages: "pairs.txt:12" (ReadPairsFile); "" when generated.
  std::string source;
};

// hloc's pair key (names_to_pair): name0 and name1 with every '/' replaced by '-', joined by '/'
// ("a/x.jpg", "b.jpg" -> "a-x.jpg/b.jpg"). It is the pair's group path in the matches file.
std::string MatchPairKey(const std::string& name0, const std::string& name1);

// hloc's pairs format: one pair per line, two image names separated by white space. Blank lines
// and lines starting with '#' are skipped; a trailing '\r' is ignored. Names cannot contain
// white space. Throws IoError "<path>:<line>: ..." for a line with another number of fields, and
// naming the file when it cannot be read.
std::vector<ImagePair> ReadPairsFile(const std::string& path);
// Every pair (i, j), i < j, of `names` sorted by name (byte order), in that order:
// n (n - 1) / 2 pairs. Duplicate names count once.
std::vector<ImagePair> ExhaustivePairs(std::vector<std::string> names);
// Each image of `names` sorted by name with the next `window` images (window >= 1; fewer near
// the end): for n images, sum over i of min(window, n - 1 - i) pairs. Throws InvalidArgument for
// window < 1.
std::vector<ImagePair> SequentialPairs(std::vector<std::string> names, int window);

// The image names of a features file (the groups holding a `keypoints` dataset; "a/b.jpg" for
// a nested group), sorted. Throws IoError naming the file when it is missing or not readable
// HDF5 (a file on which libhdf5 crashes is refused too: io::CheckReadInChild).
std::vector<std::string> ListFeatureImages(const std::string& features);

// The images of a COLMAP database that have keypoints and descriptors, sorted. Throws IoError
// naming the file when it is missing or not a COLMAP database.
std::vector<std::string> ListDatabaseImages(const std::string& database);

enum class GeometricVerification { kNone, kFundamental, kHomography };

// "none", "fundamental", "homography".
std::string ToString(GeometricVerification verification);
// Inverse of ToString; throws InvalidArgument listing the valid names.
GeometricVerification ParseGeometricVerification(const std::string& name);

struct MatchFeaturesOptions {
  // The features file (hloc layout: per image `keypoints` N x 2 and `descriptors` D x N, any
  // float or integer dtype) and the matches file to write; they must be different files.
  std::string features;
  std::string output;
  // Instead of features and output (which must then be empty): a COLMAP database
  // (docs/matching.md, section "COLMAP database") read for its images' keypoints and uint8
  // descriptors and written: per pair `matches` (uint32 rows x 2, every descriptor match) and,
  // with verification, `two_view_geometries` (the inliers; config UNCALIBRATED = 3 with F for a
  // fundamental matrix, PLANAR = 4 with H for a homography, DEGENERATE = 1 without inliers).
  // Without resume its matches and two_view_geometries are replaced.
  std::string database;
  // The matching rule (ness/matching.hpp). Defaults here: the two-sided Lowe ratio 0.8 (hloc's
  // and COLMAP's usual value for SIFT) and the mutual check. match.num_threads is not used:
  // pairs are matched in parallel, each on one thread.
  MatchOptions match = [] {
    MatchOptions m;
    m.ratio = 0.8;
    return m;
  }();
  // Geometric verification of each pair's matches: a homography (cv::findHomography) or a
  // fundamental matrix (cv::findFundamentalMat), both with cv::USAC_DEFAULT (deterministic: a
  // fixed seed); only the inliers are kept. A pair with fewer matches than the minimal sample
  // (4 for a homography, 8 for a fundamental matrix) or without a model keeps none.
  GeometricVerification verify = GeometricVerification::kNone;
  // The inlier threshold in pixels: reprojection error (homography) or Sampson distance
  // (fundamental). > 0 and finite.
  double ransac_threshold_px = 4.0;
  double ransac_confidence = 0.999;   // in (0, 1)
  int ransac_max_iterations = 10000;  // >= 1
  // Pairs matched at once, in [1, 256]. The output does not depend on it.
  int threads = 2;
  // Skip the pairs the output already holds (its key or the reversed pair's key); refused when
  // the output records other matching settings. Otherwise an existing output is replaced.
  bool resume = false;
  // Durable progress: the output is brought up to date every checkpoint_seconds (0: off); a
  // checkpoint copies the whole file, so the next one waits at least 20 times as long as the
  // last one took.
  double checkpoint_seconds = 120;

  // Returns false and fills *error ("Invalid MatchFeaturesOptions::threads = 0. Violated
  // constraint: threads in [1, 256]") when an option is invalid.
  bool Check(std::string* error) const;
};

struct MatchFeaturesProgress {
  int done = 0;   // pairs finished (written or skipped)
  int total = 0;  // pairs to finish
  double seconds = 0;
};

struct MatchFeaturesCallbacks {
  // Optional: called on the calling thread after each batch of pairs.
  std::function<void(const MatchFeaturesProgress&)> progress;
  // Optional: when it becomes true, no new batch is started; the pairs done are committed.
  const std::atomic<bool>* cancel = nullptr;
};

struct MatchFeaturesSummary {
  int total = 0;          // distinct pairs (after dropping repeats)
  int duplicates = 0;     // pairs dropped: the same pair, or its reverse, listed earlier
  int written = 0;        // pairs matched and written by this run
  int skipped = 0;        // already in the output (resume)
  long long matches = 0;  // matches written by this run (after verification)
  bool cancelled = false;
  double seconds = 0;
  int checkpoints = 0;
  // Temporary files of ended runs removed next to the output.
  std::vector<std::string> stale_files_removed;
};

// Matches `pairs` and writes the output (hloc's layout, docs/matching.md): per pair a group
// MatchPairKey(name0, name1) with `matches0` int32 [N0] (index into image 1's keypoints, -1
// unmatched) and `matching_scores0` float32 [N0] (cosine similarity of the two descriptors, 0
// when unmatched); pairs are written in list order whatever the thread count. A pair listed
// again, or reversed, is matched once (the first). The output is locked and written through a
// working file (temporary file + rename), so it is never half-written; it is committed at the
// end and when `cancel` stops the run.
// Before any work, throws InvalidArgument for bad options, a pair naming an image the features
// file lacks ("<source>: image 'x' is not in the features file F"), two different pairs with the
// same key ("a/b.jpg" and "a-b.jpg"), or an output that is the features file; IoError naming the
// file for an unreadable features file, an image without descriptors, or descriptors of
// different lengths within a pair. An IoError during the run (a failed read or write) leaves
// the output at its last checkpoint.
MatchFeaturesSummary MatchFeatures(const std::vector<ImagePair>& pairs,
                                   const MatchFeaturesOptions& options,
                                   const MatchFeaturesCallbacks& callbacks = {});

}  // namespace ness
