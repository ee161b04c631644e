// SPDX-License-Identifier: MIT
// A small RAII layer over the SQLite C API: a connection and prepared statements whose errors
// become IoError naming the database file. Used by the COLMAP database output
// (colmap_db.hpp). Internal to libness.
#pragma once

#include <sqlite3.h>

#include <cstdint>
#include <string>
#include <vector>

namespace ness::io {

class SqliteStmt;

class SqliteDb {
 public:
  // Opens `path` (read-only, or read-write creating it). Throws IoError naming `name` (the file
  // messages name; defaults to `path`) when SQLite cannot open it.
  SqliteDb(const std::string& path, bool read_only, std::string name = "");
  ~SqliteDb();
  SqliteDb(const SqliteDb&) = delete;
  SqliteDb& operator=(const SqliteDb&) = delete;

  sqlite3* get() const { return db_; }
  const std::string& name() const { return name_; }
  // Runs `sql` (one or more statements without results). Throws IoError.
  void Exec(const std::string& sql);
  SqliteStmt Prepare(const std::string& sql);
  // Whether the database has a table `table`.
  bool HasTable(const std::string& table);
  // The names of the columns of `table` in order (empty when there is no such table).
  std::vector<std::string> Columns(const std::string& table);
  // Closes the connection; throws IoError when SQLite cannot (statements still open).
  void Close();
  // "<name>: <what>: <SQLite's message>".
  [[noreturn]] void Fail(const std::string& what) const;

 private:
  sqlite3* db_ = nullptr;
  std::string name_;
};

class SqliteStmt {
 public:
  SqliteStmt(SqliteDb* db, sqlite3_stmt* stmt, std::string sql);
  ~SqliteStmt();
  SqliteStmt(SqliteStmt&& other) noexcept;
  SqliteStmt(const SqliteStmt&) = delete;
  SqliteStmt& operator=(const SqliteStmt&) = delete;

  // Parameters are numbered from 1, as in SQLite. The blob and text are copied.
  SqliteStmt& Bind(int index, int64_t value);
  SqliteStmt& Bind(int index, double value);
  SqliteStmt& Bind(int index, const std::string& text);
  SqliteStmt& BindBlob(int index, const void* data, size_t bytes);
  SqliteStmt& BindNull(int index);
  // Steps once: true for a result row, false when done. Throws IoError.
  bool Step();
  // Steps to the end (a statement without results). Throws IoError.
  void Run();
  void Reset();

  // Columns are numbered from 0, as in SQLite.
  int64_t Int(int column) const;
  double Real(int column) const;
  std::string Text(int column) const;
  std::vector<uint8_t> Blob(int column) const;
  bool IsNull(int column) const;

 private:
  SqliteDb* db_;
  sqlite3_stmt* stmt_;
  std::string sql_;
};

}  // namespace ness::io
