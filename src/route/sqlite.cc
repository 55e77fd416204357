#include "src/route/sqlite.h"

namespace retrace::internal {
namespace {

// One wording per failure, whether it came from sqlite3_exec or a statement.
Status Describe(const std::string& path, int rc, const std::string& text, const std::string& what) {
  switch (rc & 0xff) {
    case SQLITE_NOTADB:
    case SQLITE_CORRUPT: return Status::CorruptData(path + " is not a readable route file (" + text + ")");
    case SQLITE_FULL:
      return Status::IoError(path + ": the disk is full" + (what.empty() ? "" : " (" + what + ")") +
                             "; every keyframe committed before is kept");
    case SQLITE_CANTOPEN: return Status::IoError(path + ": " + what + " (" + text + ")");
    default: return Status::IoError(path + ": " + (what.empty() ? "" : what + ": ") + text);
  }
}

}  // namespace

SqliteDatabase::~SqliteDatabase() { Close(); }

Status SqliteDatabase::Open(const std::string& path, int flags) {
  Close();
  path_ = path;
  const int rc = sqlite3_open_v2(path.c_str(), &db_, flags, nullptr);
  if (rc != SQLITE_OK) {
    Status status = Error("cannot open");
    Close();
    return status;
  }
  sqlite3_extended_result_codes(db_, 1);
  // Another process (a reader) may hold the file briefly.
  sqlite3_busy_timeout(db_, 2000);
  return Status::Ok();
}

void SqliteDatabase::Close() {
  if (db_ != nullptr) sqlite3_close_v2(db_);
  db_ = nullptr;
}

Status SqliteDatabase::Execute(const std::string& sql) {
  char* message = nullptr;
  const int rc = sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &message);
  if (rc == SQLITE_OK) return Status::Ok();
  const std::string text = message != nullptr ? message : sqlite3_errstr(rc);
  sqlite3_free(message);
  // sqlite3_exec returns the primary code; the connection knows the extended one.
  const int code = db_ != nullptr ? sqlite3_extended_errcode(db_) : rc;
  return Describe(path_, (code & 0xff) == (rc & 0xff) ? code : rc, text, "");
}

Status SqliteDatabase::Error(const std::string& what) const {
  const int rc = db_ != nullptr ? sqlite3_extended_errcode(db_) : SQLITE_CANTOPEN;
  return Describe(path_, rc, db_ != nullptr ? sqlite3_errmsg(db_) : sqlite3_errstr(rc), what);
}

SqliteStatement::~SqliteStatement() { Finalize(); }

void SqliteStatement::Finalize() {
  if (statement_ != nullptr) sqlite3_finalize(statement_);
  statement_ = nullptr;
}

Status SqliteStatement::Prepare(const SqliteDatabase& db, const std::string& sql) {
  if (statement_ != nullptr) sqlite3_finalize(statement_);
  statement_ = nullptr;
  if (sqlite3_prepare_v2(db.get(), sql.c_str(), -1, &statement_, nullptr) != SQLITE_OK) {
    return db.Error("cannot prepare '" + sql + "'");
  }
  return Status::Ok();
}

void SqliteStatement::Bind(int column, double value) { sqlite3_bind_double(statement_, column, value); }
void SqliteStatement::Bind(int column, std::int64_t value) { sqlite3_bind_int64(statement_, column, value); }
void SqliteStatement::Bind(int column, const std::string& value) {
  sqlite3_bind_text(statement_, column, value.data(), static_cast<int>(value.size()), SQLITE_TRANSIENT);
}
void SqliteStatement::Bind(int column, std::span<const std::uint8_t> blob) {
  if (blob.empty()) {
    sqlite3_bind_null(statement_, column);
  } else {
    sqlite3_bind_blob(statement_, column, blob.data(), static_cast<int>(blob.size()), SQLITE_TRANSIENT);
  }
}
int SqliteStatement::Step() { return sqlite3_step(statement_); }
void SqliteStatement::Reset() {
  sqlite3_reset(statement_);
  sqlite3_clear_bindings(statement_);
}
double SqliteStatement::ColumnDouble(int column) const { return sqlite3_column_double(statement_, column); }
std::int64_t SqliteStatement::ColumnInt(int column) const { return sqlite3_column_int64(statement_, column); }
std::string SqliteStatement::ColumnText(int column) const {
  const unsigned char* text = sqlite3_column_text(statement_, column);
  return text != nullptr ? std::string(reinterpret_cast<const char*>(text),
                                       static_cast<std::size_t>(sqlite3_column_bytes(statement_, column)))
                         : std::string();
}
std::span<const std::uint8_t> SqliteStatement::ColumnBlob(int column) const {
  const void* data = sqlite3_column_blob(statement_, column);
  const int bytes = sqlite3_column_bytes(statement_, column);
  if (data == nullptr || bytes <= 0) return {};
  return {static_cast<const std::uint8_t*>(data), static_cast<std::size_t>(bytes)};
}
bool SqliteStatement::ColumnIsNull(int column) const { return sqlite3_column_type(statement_, column) == SQLITE_NULL; }
bool SqliteStatement::ColumnIsNumber(int column) const {
  const int type = sqlite3_column_type(statement_, column);
  return type == SQLITE_INTEGER || type == SQLITE_FLOAT;
}

}  // namespace retrace::internal
