// SPDX-License-Identifier: MIT
// Where ness::MatchFeatures writes each pair's result: hloc's matches file (HDF5) or a COLMAP
// database's matches / two_view_geometries tables (colmap_db_matches.hpp). Used by the calling
// thread only. Internal to libness.
#pragma once

#include <string>
#include <vector>

#include "ness/match_features.hpp"

#include "libness/src/match/pair_matching.hpp"

namespace ness::match_internal {

class MatchSink {
 public:
  virtual ~MatchSink() = default;
  // Whether the output already holds the pair (either order).
  virtual bool Contains(const ImagePair& pair) const = 0;
  // Adds the pair's result. Throws IoError naming the output.
  virtual void Write(const ImagePair& pair, const PairResult& result) = 0;
  // Makes the output durable as it is now.
  virtual void Checkpoint() = 0;
  // Makes the output final.
  virtual void Commit() = 0;
  virtual std::vector<std::string> stale_files_removed() const = 0;
};

}  // namespace ness::match_internal
