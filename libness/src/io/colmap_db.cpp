// SPDX-License-Identifier: MIT
// COLMAP database schema, pair ids, settings tables and the working copy (colmap_db.hpp).
// The column names and types are those of the database `colmap database_creator` (3.8) makes.
#include "libness/src/io/colmap_db.hpp"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <map>
#include <optional>
#include <system_error>

#include "ness/error.hpp"

#include "base/io/atomic_file.hpp"

namespace ness::io {

namespace {

namespace fs = std::filesystem;

constexpr const char* kSchema = R"SQL(
CREATE TABLE IF NOT EXISTS cameras (
  camera_id INTEGER PRIMARY KEY AUTOINCREMENT NOT NULL,
  model INTEGER NOT NULL,
  width INTEGER NOT NULL,
  height INTEGER NOT NULL,
  params BLOB,
  prior_focal_length INTEGER NOT NULL);
CREATE TABLE IF NOT EXISTS images (
  image_id INTEGER PRIMARY KEY AUTOINCREMENT NOT NULL,
  name TEXT NOT NULL UNIQUE,
  camera_id INTEGER NOT NULL,
  prior_qw REAL, prior_qx REAL, prior_qy REAL, prior_qz REAL,
  prior_tx REAL, prior_ty REAL, prior_tz REAL,
  CONSTRAINT image_id_check CHECK(image_id >= 0 and image_id < 2147483647),
  FOREIGN KEY(camera_id) REFERENCES cameras(camera_id));
CREATE UNIQUE INDEX IF NOT EXISTS index_name ON images(name);
CREATE TABLE IF NOT EXISTS keypoints (
  image_id INTEGER PRIMARY KEY NOT NULL,
  rows INTEGER NOT NULL,
  cols INTEGER NOT NULL,
  data BLOB,
  FOREIGN KEY(image_id) REFERENCES images(image_id) ON DELETE CASCADE);
CREATE TABLE IF NOT EXISTS descriptors (
  image_id INTEGER PRIMARY KEY NOT NULL,
  rows INTEGER NOT NULL,
  cols INTEGER NOT NULL,
  data BLOB,
  FOREIGN KEY(image_id) REFERENCES images(image_id) ON DELETE CASCADE);
CREATE TABLE IF NOT EXISTS matches (
  pair_id INTEGER PRIMARY KEY NOT NULL,
  rows INTEGER NOT NULL,
  cols INTEGER NOT NULL,
  data BLOB);
CREATE TABLE IF NOT EXISTS two_view_geometries (
  pair_id INTEGER PRIMARY KEY NOT NULL,
  rows INTEGER NOT NULL,
  cols INTEGER NOT NULL,
  data BLOB,
  config INTEGER NOT NULL,
  F BLOB, E BLOB, H BLOB, qvec BLOB, tvec BLOB);
CREATE TABLE IF NOT EXISTS ness_settings (key TEXT PRIMARY KEY NOT NULL, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS ness_match_settings (key TEXT PRIMARY KEY NOT NULL, value TEXT NOT NULL);
)SQL";

// The columns COLMAP reads, per table.
const std::map<std::string, std::vector<std::string>>& RequiredColumns() {
  static const std::map<std::string, std::vector<std::string>> columns = {
      {"cameras", {"camera_id", "model", "width", "height", "params", "prior_focal_length"}},
      {"images", {"image_id", "name", "camera_id"}},
      {"keypoints", {"image_id", "rows", "cols", "data"}},
      {"descriptors", {"image_id", "rows", "cols", "data"}},
      {"matches", {"pair_id", "rows", "cols", "data"}},
      {"two_view_geometries", {"pair_id", "rows", "cols", "data", "config", "F", "E", "H"}},
  };
  return columns;
}

struct CameraModel {
  const char* name;
  int id;
  int num_params;
  const char* params;
};
constexpr CameraModel kCameraModels[] = {
    {"SIMPLE_PINHOLE", 0, 3, "f, cx, cy"},
    {"PINHOLE", 1, 4, "fx, fy, cx, cy"},
    {"SIMPLE_RADIAL", 2, 4, "f, cx, cy, k"},
    {"RADIAL", 3, 5, "f, cx, cy, k1, k2"},
    {"OPENCV", 4, 8, "fx, fy, cx, cy, k1, k2, p1, p2"},
};

const CameraModel* FindCameraModel(const std::string& name) {
  for (const auto& m : kCameraModels) {
    if (name == m.name) return &m;
  }
  return nullptr;
}

}  // namespace

int ColmapCameraModelId(const std::string& model) {
  const CameraModel* m = FindCameraModel(model);
  return m ? m->id : -1;
}

int ColmapCameraParamCount(const std::string& model) {
  const CameraModel* m = FindCameraModel(model);
  return m ? m->num_params : -1;
}

std::string ColmapCameraModelNames() {
  std::string names;
  for (const auto& m : kCameraModels) names += (names.empty() ? "" : ", ") + std::string(m.name);
  return names;
}

std::string ColmapCameraParamNames(const std::string& model) {
  const CameraModel* m = FindCameraModel(model);
  return m ? m->params : "";
}

std::vector<double> DefaultColmapCameraParams(const std::string& model, int width, int height) {
  const double f = 1.2 * std::max(width, height);
  const double cx = width / 2.0, cy = height / 2.0;
  const int n = ColmapCameraParamCount(model);
  if (n < 0) throw InvalidArgument("unknown camera model '" + model + "'");
  std::vector<double> params(static_cast<size_t>(n), 0.0);
  if (model == "PINHOLE" || model == "OPENCV") {
    params[0] = params[1] = f;
    params[2] = cx;
    params[3] = cy;
  } else {
    params[0] = f;
    params[1] = cx;
    params[2] = cy;
  }
  return params;
}

int64_t ColmapPairId(int64_t image_id1, int64_t image_id2, bool* swapped) {
  const bool swap = image_id1 > image_id2;
  if (swapped) *swapped = swap;
  if (swap) std::swap(image_id1, image_id2);
  return image_id1 * kColmapMaxImageId + image_id2;
}

std::pair<int64_t, int64_t> ColmapImageIdsOf(int64_t pair_id) {
  const int64_t id2 = pair_id % kColmapMaxImageId;
  return {(pair_id - id2) / kColmapMaxImageId, id2};
}

void CreateColmapSchema(SqliteDb* db) { db->Exec(kSchema); }

void CheckColmapSchema(SqliteDb* db) {
  for (const auto& [table, required] : RequiredColumns()) {
    const std::vector<std::string> have = db->Columns(table);
    if (have.empty()) {
      throw IoError(db->name() + ": not a COLMAP database (no table '" + table + "')");
    }
    for (const auto& column : required) {
      bool found = false;
      for (const auto& h : have) found = found || h == column;
      if (!found) {
        throw IoError(db->name() + ": not a COLMAP 3.8 database (table '" + table +
                      "' has no column '" + column + "')");
      }
    }
  }
}

Settings ReadSettingsTable(SqliteDb* db, const std::string& table) {
  Settings settings;
  if (!db->HasTable(table)) return settings;
  SqliteStmt q = db->Prepare("SELECT key, value FROM " + table);
  while (q.Step()) settings[q.Text(0)] = q.Text(1);
  return settings;
}

void WriteSettingsTable(SqliteDb* db, const std::string& table, const Settings& settings) {
  db->Exec("DELETE FROM " + table);
  SqliteStmt insert = db->Prepare("INSERT INTO " + table + " (key, value) VALUES (?, ?)");
  for (const auto& [key, value] : settings) {
    insert.Reset();
    insert.Bind(1, key).Bind(2, value).Run();
  }
}

std::string CompareSettingsTable(const std::string& output,
                                 const Settings& recorded,
                                 const Settings& run) {
  std::vector<std::string> keys;
  std::map<std::string, std::optional<std::string>> values;
  for (const auto& [key, value] : recorded) {
    keys.push_back(key);
    values[key] = value;
  }
  for (const auto& [key, value] : run) {
    (void)value;
    keys.push_back(key);
  }
  return CompareSettings(output, keys, values, run, true);
}

ColmapDbWorkingFile::ColmapDbWorkingFile(const std::string& output, bool copy_existing)
    : output_(output) {
  std::error_code ec;
  if (fs::is_directory(output_, ec)) {
    throw IoError(output_ + ": is a directory; the COLMAP database is one file (database.db)");
  }
  lock_ = std::make_unique<OutputLock>(output_);
  const fs::path parent = fs::path(output_).parent_path();
  stale_ = RemoveStaleTempFiles(
      parent.empty() ? "." : parent.string(), false, fs::path(output_).filename().string());
  if (parent.empty()) {
    for (auto& f : stale_) f = fs::path(f).filename().string();
  }
  tmp_ = TempPathFor(output_);
  if (copy_existing && fs::exists(output_, ec)) {
    fs::copy_file(output_, tmp_, fs::copy_options::overwrite_existing, ec);
    if (ec) {
      std::remove(tmp_.c_str());
      throw IoError(output_ + ": cannot copy the database for writing: " + ec.message());
    }
    copied_ = true;
  }
  try {
    db_ = std::make_unique<SqliteDb>(tmp_, false, output_);
    // The rollback journal in memory: no journal file beside the working copy. A crash can
    // only damage the working copy, which is then a stale temporary file; <output> changes
    // only by a copy of a committed working copy or by the final rename.
    db_->Exec("PRAGMA journal_mode = MEMORY; PRAGMA foreign_keys = ON;");
    if (copied_) {
      // A file SQLite does not recognise fails here, on its first read.
      db_->Exec("SELECT count(*) FROM sqlite_master");
    }
    db_->Exec("BEGIN");
  } catch (const IoError& e) {
    db_.reset();
    std::remove(tmp_.c_str());
    throw IoError(std::string(e.what()) + (copied_ ? " (not an SQLite database?)" : ""));
  }
}

ColmapDbWorkingFile::~ColmapDbWorkingFile() { Abandon(); }

void ColmapDbWorkingFile::Checkpoint() {
  if (!db_) return;
  db_->Exec("COMMIT");
  try {
    CopyFileAtomic(tmp_, output_);
  } catch (...) {
    db_->Exec("BEGIN");
    throw;
  }
  db_->Exec("BEGIN");
}

void ColmapDbWorkingFile::Commit() {
  if (!db_) return;
  try {
    db_->Exec("COMMIT");
    db_->Close();
  } catch (...) {
    Abandon();
    throw;
  }
  db_.reset();
  RenameFile(tmp_, output_);
}

void ColmapDbWorkingFile::Abandon() {
  if (!db_) return;
  db_.reset();  // closing without COMMIT rolls the transaction back
  std::remove(tmp_.c_str());
}

}  // namespace ness::io
