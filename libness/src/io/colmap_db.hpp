// SPDX-License-Identifier: MIT
// A COLMAP database (SQLite) as ness writes it: COLMAP 3.8's schema (cameras, images,
// keypoints, descriptors, matches, two_view_geometries) plus ness's settings tables, COLMAP's
// pair_id, camera models, and the working copy through which the database is written (locked,
// "<output>.tmp.*", checkpointed by a durable copy, committed by a rename: the database is
// never half-written). Layout: docs/matching.md, section "COLMAP database". Internal.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "libness/src/io/output_lock.hpp"
#include "libness/src/io/output_settings.hpp"
#include "libness/src/io/sqlite_db.hpp"

namespace ness::io {

// COLMAP's image_id limit and pair_id: image_id1 * 2147483647 + image_id2 with
// image_id1 < image_id2 (ids are swapped when needed: *swapped tells).
constexpr int64_t kColmapMaxImageId = 2147483647;
int64_t ColmapPairId(int64_t image_id1, int64_t image_id2, bool* swapped = nullptr);
std::pair<int64_t, int64_t> ColmapImageIdsOf(int64_t pair_id);

// COLMAP 3.8's TwoViewGeometry::ConfigurationType values.
enum class ColmapTwoViewConfig : int {
  kUndefined = 0,
  kDegenerate = 1,
  kCalibrated = 2,
  kUncalibrated = 3,
  kPlanar = 4,
  kPanoramic = 5,
  kPlanarOrPanoramic = 6,
  kWatermark = 7,
  kMultiple = 8,
};

// COLMAP's camera models that ness writes: SIMPLE_PINHOLE (f, cx, cy), PINHOLE (fx, fy, cx,
// cy), SIMPLE_RADIAL (f, cx, cy, k), RADIAL (f, cx, cy, k1, k2), OPENCV (fx, fy, cx, cy, k1, k2,
// p1, p2). Id and parameter count, or -1 for another name; "SIMPLE_PINHOLE, PINHOLE, ...".
int ColmapCameraModelId(const std::string& model);
int ColmapCameraParamCount(const std::string& model);
std::string ColmapCameraModelNames();
// The parameter names of `model` in COLMAP's order: "f, cx, cy, k".
std::string ColmapCameraParamNames(const std::string& model);
// COLMAP feature_extractor's default parameters for an image of width x height pixels: focal
// 1.2 * max(width, height), principal point at the image centre, no distortion.
std::vector<double> DefaultColmapCameraParams(const std::string& model, int width, int height);

// The table that records ness extract's settings (key TEXT PRIMARY KEY, value TEXT), and that
// of ness match's.
constexpr const char* kColmapExtractSettingsTable = "ness_settings";
constexpr const char* kColmapMatchSettingsTable = "ness_match_settings";

// Creates COLMAP 3.8's tables and index (IF NOT EXISTS) and the two settings tables.
void CreateColmapSchema(SqliteDb* db);
// Throws IoError "<name>: not a COLMAP database (no table 'keypoints')" when a table COLMAP
// needs is missing or lacks one of its columns.
void CheckColmapSchema(SqliteDb* db);

// Settings tables: read (nullopt per absent key) and replace.
Settings ReadSettingsTable(SqliteDb* db, const std::string& table);
void WriteSettingsTable(SqliteDb* db, const std::string& table, const Settings& settings);
// "" when `recorded` equals `run` key for key; else CompareSettings' message for `output`.
std::string CompareSettingsTable(const std::string& output,
                                 const Settings& recorded,
                                 const Settings& run);

// The working copy of a database output: locks "<output>.lock", removes stale temporary files of
// <output>, and opens "<output>.tmp.<pid>.<n>": a copy of <output> when `copy_existing` and it
// exists, else a new file. All writes happen in one transaction per checkpoint.
class ColmapDbWorkingFile {
 public:
  ColmapDbWorkingFile(const std::string& output, bool copy_existing);
  // Abandon().
  ~ColmapDbWorkingFile();
  ColmapDbWorkingFile(const ColmapDbWorkingFile&) = delete;
  ColmapDbWorkingFile& operator=(const ColmapDbWorkingFile&) = delete;

  SqliteDb* db() { return db_.get(); }
  bool valid() const { return db_ != nullptr; }
  bool copied() const { return copied_; }
  const std::string& output() const { return output_; }
  const std::vector<std::string>& stale_files_removed() const { return stale_; }

  // Commits the open transaction and makes <output> a durable copy of the working file.
  void Checkpoint();
  // Commits, closes and renames the working file over <output>. No-op when closed.
  void Commit();
  // Rolls back, closes and removes the working file; <output> keeps its last checkpoint.
  void Abandon();

 private:
  std::string output_;
  std::unique_ptr<OutputLock> lock_;
  std::vector<std::string> stale_;
  std::string tmp_;
  std::unique_ptr<SqliteDb> db_;
  bool copied_ = false;
};

}  // namespace ness::io
