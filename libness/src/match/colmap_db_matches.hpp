// SPDX-License-Identifier: MIT
// `ness match --database`: a COLMAP database (io/colmap_db.hpp) as both the features read
// (keypoints rows x 2, 4 or 6 float32, descriptors rows x D uint8) and the output written
// (`matches` uint32 rows x 2 per pair; with verification `two_view_geometries`), through the
// database's working copy (locked, committed by a rename). docs/matching.md, section "COLMAP
// database". Internal to libness.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "libness/src/io/colmap_db.hpp"
#include "libness/src/io/feature_source.hpp"
#include "libness/src/match/match_sink.hpp"

namespace ness::match_internal {

// The images of `database` that have keypoints and descriptors, sorted. Throws IoError naming
// the file when it is missing or not a COLMAP database.
std::vector<std::string> ListColmapDbImages(const std::string& database);

class ColmapDbMatches : public io::FeatureSource, public MatchSink {
 public:
  // Opens the working copy of options.database (which must exist). With options.resume, the
  // pairs already in `matches` are kept (the recorded `ness_match_settings` must equal
  // `settings`); otherwise the tables matches and two_view_geometries are emptied first.
  // Throws IoError / InvalidArgument naming the database.
  ColmapDbMatches(const MatchFeaturesOptions& options, const io::Settings& settings);

  const std::string& path() const override { return path_; }
  const std::set<std::string>& images() const override { return images_; }
  void DescriptorShape(const std::string& name,
                       long long* num_keypoints,
                       long long* dim) const override;
  io::StoredFeatures Read(const std::string& name) const override;

  bool Contains(const ImagePair& pair) const override;
  void Write(const ImagePair& pair, const PairResult& result) override;
  void Checkpoint() override { file_->Checkpoint(); }
  void Commit() override { file_->Commit(); }
  std::vector<std::string> stale_files_removed() const override {
    return file_->stale_files_removed();
  }

 private:
  int64_t IdOf(const std::string& name) const { return ids_.at(name); }

  std::string path_;
  GeometricVerification verify_;
  std::unique_ptr<io::ColmapDbWorkingFile> file_;
  std::set<std::string> images_;
  std::map<std::string, int64_t> ids_;
  std::set<int64_t> pairs_;  // pair_ids in `matches`
};

}  // namespace ness::match_internal
