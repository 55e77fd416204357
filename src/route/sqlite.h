#pragma once

// A thin RAII layer over the SQLite C API: the few calls the route store
// needs, each failure turned into a Status that names the file.

#include <sqlite3.h>

#include <cstdint>
#include <span>
#include <string>

#include "retrace/core/status.h"

namespace retrace::internal {

class SqliteDatabase {
 public:
  SqliteDatabase() = default;
  ~SqliteDatabase();
  SqliteDatabase(const SqliteDatabase&) = delete;
  SqliteDatabase& operator=(const SqliteDatabase&) = delete;

  Status Open(const std::string& path, int flags);
  void Close();
  bool is_open() const { return db_ != nullptr; }
  sqlite3* get() const { return db_; }
  const std::string& path() const { return path_; }

  // Runs statements without results.
  Status Execute(const std::string& sql);
  // The error of the last call, as a Status with `what` as context.
  Status Error(const std::string& what) const;

 private:
  sqlite3* db_ = nullptr;
  std::string path_;
};

class SqliteStatement {
 public:
  SqliteStatement() = default;
  ~SqliteStatement();
  SqliteStatement(const SqliteStatement&) = delete;
  SqliteStatement& operator=(const SqliteStatement&) = delete;

  Status Prepare(const SqliteDatabase& db, const std::string& sql);
  void Bind(int column, double value);
  void Bind(int column, std::int64_t value);
  void Bind(int column, const std::string& value);
  void Bind(int column, std::span<const std::uint8_t> blob);  // empty = NULL
  // SQLITE_ROW, SQLITE_DONE or an error code.
  int Step();
  void Reset();
  void Finalize();

  double ColumnDouble(int column) const;
  std::int64_t ColumnInt(int column) const;
  std::string ColumnText(int column) const;
  std::span<const std::uint8_t> ColumnBlob(int column) const;
  bool ColumnIsNull(int column) const;
  // An INTEGER or REAL (SQLite keeps what was stored: a REAL column may
  // hold text). Ask before reading the value, which converts it.
  bool ColumnIsNumber(int column) const;

 private:
  sqlite3_stmt* statement_ = nullptr;
};

}  // namespace retrace::internal
