// SPDX-License-Identifier: MIT
// Internal: COLMAP database edits through SQLite (colmap_database.hpp). Tables used:
// images(image_id, name, camera_id, ...) and cameras(camera_id, model, width, height, params
// BLOB of float64, prior_focal_length).
#include "libness/src/eval/sfm/colmap_database.hpp"

#include <sqlite3.h>

#include <memory>
#include <vector>

#include "ness/error.hpp"

namespace ness::sfm {
namespace {

struct DbCloser {
  void operator()(sqlite3* db) const { sqlite3_close(db); }
};
struct StmtFinalizer {
  void operator()(sqlite3_stmt* s) const { sqlite3_finalize(s); }
};
using Db = std::unique_ptr<sqlite3, DbCloser>;
using Stmt = std::unique_ptr<sqlite3_stmt, StmtFinalizer>;

Stmt Prepare(sqlite3* db, const std::string& sql, const std::string& path) {
  sqlite3_stmt* s = nullptr;
  if (sqlite3_prepare_v2(db, sql.c_str(), -1, &s, nullptr) != SQLITE_OK) {
    throw IoError("COLMAP database '" + path + "': " + sqlite3_errmsg(db) + " (" + sql + ")");
  }
  return Stmt(s);
}

}  // namespace

int SetImageCameras(const std::string& database_path,
                    const std::map<std::string, TextCamera>& cameras_by_name) {
  sqlite3* raw = nullptr;
  if (sqlite3_open_v2(database_path.c_str(), &raw, SQLITE_OPEN_READWRITE, nullptr) != SQLITE_OK) {
    const std::string why = raw ? sqlite3_errmsg(raw) : "out of memory";
    sqlite3_close(raw);
    throw IoError("cannot open COLMAP database '" + database_path + "': " + why);
  }
  Db db(raw);
  struct Row {
    long long camera_id;
    std::string name;
    long long width, height;
  };
  std::vector<Row> rows;
  {
    Stmt q = Prepare(db.get(),
                     "SELECT images.camera_id, images.name, cameras.width, cameras.height FROM "
                     "images JOIN cameras ON images.camera_id = cameras.camera_id",
                     database_path);
    while (sqlite3_step(q.get()) == SQLITE_ROW) {
      const auto* text = reinterpret_cast<const char*>(sqlite3_column_text(q.get(), 1));
      rows.push_back({sqlite3_column_int64(q.get(), 0),
                      text ? text : "",
                      sqlite3_column_int64(q.get(), 2),
                      sqlite3_column_int64(q.get(), 3)});
    }
  }
  Stmt update = Prepare(db.get(),
                        "UPDATE cameras SET model = ?, width = ?, height = ?, params = ?, "
                        "prior_focal_length = 1 WHERE camera_id = ?",
                        database_path);
  sqlite3_exec(db.get(), "BEGIN", nullptr, nullptr, nullptr);
  for (const Row& r : rows) {
    auto it = cameras_by_name.find(r.name);
    if (it == cameras_by_name.end())
      throw IoError("COLMAP database '" + database_path + "': image '" + r.name +
                    "' has no reference camera");
    const TextCamera& c = it->second;
    if (c.width != r.width || c.height != r.height) {
      throw IoError("image '" + r.name + "' is " + std::to_string(r.width) + " x " +
                    std::to_string(r.height) + " pixels but its reference camera is " +
                    std::to_string(c.width) + " x " + std::to_string(c.height));
    }
    sqlite3_reset(update.get());
    sqlite3_bind_int(update.get(), 1, CameraModelId(c.model));
    sqlite3_bind_int64(update.get(), 2, c.width);
    sqlite3_bind_int64(update.get(), 3, c.height);
    sqlite3_bind_blob(update.get(),
                      4,
                      c.params.data(),
                      static_cast<int>(c.params.size() * sizeof(double)),
                      SQLITE_TRANSIENT);
    sqlite3_bind_int64(update.get(), 5, r.camera_id);
    if (sqlite3_step(update.get()) != SQLITE_DONE)
      throw IoError("COLMAP database '" + database_path + "': " + sqlite3_errmsg(db.get()));
  }
  if (sqlite3_exec(db.get(), "COMMIT", nullptr, nullptr, nullptr) != SQLITE_OK)
    throw IoError("COLMAP database '" + database_path + "': " + sqlite3_errmsg(db.get()));
  return static_cast<int>(rows.size());
}

}  // namespace ness::sfm
