// SPDX-License-Identifier: MIT
// SqliteDb and SqliteStmt (sqlite_db.hpp) on the SQLite C API.
#include "libness/src/io/sqlite_db.hpp"

#include <limits>
#include <utility>

#include "ness/error.hpp"

namespace ness::io {

SqliteDb::SqliteDb(const std::string& path, bool read_only, std::string name)
    : name_(name.empty() ? path : std::move(name)) {
  const int flags = read_only ? SQLITE_OPEN_READONLY : SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE;
  if (sqlite3_open_v2(path.c_str(), &db_, flags, nullptr) != SQLITE_OK) {
    const std::string why = db_ ? sqlite3_errmsg(db_) : "out of memory";
    sqlite3_close(db_);
    db_ = nullptr;
    throw IoError(name_ + ": cannot open the SQLite database: " + why);
  }
  sqlite3_busy_timeout(db_, 5000);
  sqlite3_extended_result_codes(db_, 1);
}

SqliteDb::~SqliteDb() {
  if (db_) sqlite3_close(db_);
}

void SqliteDb::Fail(const std::string& what) const {
  throw IoError(name_ + ": " + what + ": " + (db_ ? sqlite3_errmsg(db_) : "closed"));
}

void SqliteDb::Exec(const std::string& sql) {
  char* message = nullptr;
  if (sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &message) != SQLITE_OK) {
    const std::string why = message ? message : sqlite3_errmsg(db_);
    sqlite3_free(message);
    throw IoError(name_ + ": " + why + " (" + sql.substr(0, 80) + ")");
  }
}

SqliteStmt SqliteDb::Prepare(const std::string& sql) {
  sqlite3_stmt* stmt = nullptr;
  if (sqlite3_prepare_v2(db_, sql.c_str(), -1, &stmt, nullptr) != SQLITE_OK) {
    Fail("cannot prepare '" + sql.substr(0, 80) + "'");
  }
  return SqliteStmt(this, stmt, sql);
}

bool SqliteDb::HasTable(const std::string& table) {
  SqliteStmt q = Prepare("SELECT 1 FROM sqlite_master WHERE type = 'table' AND name = ?");
  q.Bind(1, table);
  return q.Step();
}

std::vector<std::string> SqliteDb::Columns(const std::string& table) {
  std::vector<std::string> names;
  if (!HasTable(table)) return names;
  SqliteStmt q = Prepare("PRAGMA table_info(\"" + table + "\")");
  while (q.Step()) names.push_back(q.Text(1));
  return names;
}

void SqliteDb::Close() {
  if (!db_) return;
  if (sqlite3_close(db_) != SQLITE_OK) Fail("cannot close");
  db_ = nullptr;
}

SqliteStmt::SqliteStmt(SqliteDb* db, sqlite3_stmt* stmt, std::string sql)
    : db_(db), stmt_(stmt), sql_(std::move(sql)) {}

SqliteStmt::~SqliteStmt() {
  if (stmt_) sqlite3_finalize(stmt_);
}

SqliteStmt::SqliteStmt(SqliteStmt&& other) noexcept
    : db_(other.db_), stmt_(other.stmt_), sql_(std::move(other.sql_)) {
  other.stmt_ = nullptr;
}

SqliteStmt& SqliteStmt::Bind(int index, int64_t value) {
  if (sqlite3_bind_int64(stmt_, index, value) != SQLITE_OK) db_->Fail("cannot bind");
  return *this;
}

SqliteStmt& SqliteStmt::Bind(int index, double value) {
  if (sqlite3_bind_double(stmt_, index, value) != SQLITE_OK) db_->Fail("cannot bind");
  return *this;
}

SqliteStmt& SqliteStmt::Bind(int index, const std::string& text) {
  if (sqlite3_bind_text(
          stmt_, index, text.data(), static_cast<int>(text.size()), SQLITE_TRANSIENT) !=
      SQLITE_OK) {
    db_->Fail("cannot bind");
  }
  return *this;
}

SqliteStmt& SqliteStmt::BindBlob(int index, const void* data, size_t bytes) {
  if (bytes > static_cast<size_t>(std::numeric_limits<int>::max())) {
    throw IoError(db_->name() + ": a blob of " + std::to_string(bytes) +
                  " bytes is larger than SQLite takes");
  }
  static const char kEmpty = 0;
  if (sqlite3_bind_blob(
          stmt_, index, bytes ? data : &kEmpty, static_cast<int>(bytes), SQLITE_TRANSIENT) !=
      SQLITE_OK) {
    db_->Fail("cannot bind");
  }
  return *this;
}

SqliteStmt& SqliteStmt::BindNull(int index) {
  if (sqlite3_bind_null(stmt_, index) != SQLITE_OK) db_->Fail("cannot bind");
  return *this;
}

bool SqliteStmt::Step() {
  const int rc = sqlite3_step(stmt_);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  db_->Fail("'" + sql_.substr(0, 80) + "' failed");
}

void SqliteStmt::Run() {
  while (Step()) {
  }
}

void SqliteStmt::Reset() {
  sqlite3_reset(stmt_);
  sqlite3_clear_bindings(stmt_);
}

int64_t SqliteStmt::Int(int column) const { return sqlite3_column_int64(stmt_, column); }

double SqliteStmt::Real(int column) const { return sqlite3_column_double(stmt_, column); }

std::string SqliteStmt::Text(int column) const {
  const auto* text = reinterpret_cast<const char*>(sqlite3_column_text(stmt_, column));
  return text ? std::string(text, static_cast<size_t>(sqlite3_column_bytes(stmt_, column))) : "";
}

std::vector<uint8_t> SqliteStmt::Blob(int column) const {
  const auto* data = static_cast<const uint8_t*>(sqlite3_column_blob(stmt_, column));
  const int bytes = sqlite3_column_bytes(stmt_, column);
  return data && bytes > 0 ? std::vector<uint8_t>(data, data + bytes) : std::vector<uint8_t>{};
}

bool SqliteStmt::IsNull(int column) const {
  return sqlite3_column_type(stmt_, column) == SQLITE_NULL;
}

}  // namespace ness::io
